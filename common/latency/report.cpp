#include "hapnet/latency/report.hpp"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "hapnet/latency/latency.hpp"
#include "hapnet/latency/record.hpp"

namespace hapnet::latency {
namespace {

struct Recording {
  std::string path, side, host, mode;
  double rate_hz = 0;
  std::vector<std::int64_t> rtt, offset, forward, backward;
  StreamStats stream;
};

struct LoopHist {
  std::vector<std::pair<std::int64_t, std::uint64_t>> wakeup, compute, age;  // (us, count)
};

Recording Read(const std::string& path) {
  const RecordFile f = ReadLatencyRecord(path);
  Recording r;
  r.path = path;
  r.side = f.header.side;
  r.host = f.header.host;
  r.mode = f.header.mode;
  r.rate_hz = f.header.rate_hz;
  for (const RecordRow& row : f.rows) {
    r.stream.Add(row.peer_sequence, row.t3, row.t4);
    if (row.round_trip > 0) r.rtt.push_back(row.round_trip);
    if (row.echo_sequence > 0 && row.t1 > 0) {
      const EchoResult e = ComputeEcho({row.t1, row.t2, row.t3, row.t4});
      r.offset.push_back(e.offset);
      r.forward.push_back(e.forward);
      r.backward.push_back(e.backward);
    }
  }
  return r;
}

LoopHist ReadLoop(const std::string& recording_path) {
  const std::string path = LoopHistogramPath(recording_path);
  LoopHist h;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 'b') continue;
    std::int64_t us = 0;
    unsigned long long w = 0, c = 0, a = 0;
    long long us_ll = 0;
    if (std::sscanf(line.c_str(), "%lld,%llu,%llu,%llu", &us_ll, &w, &c, &a) == 4) {
      us = us_ll;
      if (w) h.wakeup.emplace_back(us, w);
      if (c) h.compute.emplace_back(us, c);
      if (a) h.age.emplace_back(us, a);
    }
  }
  return h;
}

// Percentiles of a 1 us histogram, in ns, as a Summary.
Summary FromHistogram(const std::vector<std::pair<std::int64_t, std::uint64_t>>& h) {
  Summary s;
  std::uint64_t total = 0;
  double sum = 0;
  for (auto [us, n] : h) {
    total += n;
    sum += static_cast<double>(us) * 1e3 * static_cast<double>(n);
  }
  s.count = total;
  if (total == 0) return s;
  s.mean = sum / static_cast<double>(total);
  auto at = [&](double p) {
    const auto target = static_cast<std::uint64_t>(p / 100.0 * static_cast<double>(total - 1));
    std::uint64_t seen = 0;
    for (auto [us, n] : h) {
      seen += n;
      if (seen > target) return static_cast<double>(us) * 1e3;
    }
    return static_cast<double>(h.back().first) * 1e3;
  };
  s.p50 = at(50);
  s.p90 = at(90);
  s.p99 = at(99);
  s.p999 = at(99.9);
  s.min = static_cast<double>(h.front().first) * 1e3;
  s.max = static_cast<double>(h.back().first) * 1e3;
  return s;
}

std::string Row(const std::string& name, const Summary& s) {
  char b[256];
  std::snprintf(b, sizeof(b), "%-34s %8zu %9.1f %9.1f %9.1f %9.1f %10.1f\n", name.c_str(), s.count,
                s.p50 / 1e3, s.p90 / 1e3, s.p99 / 1e3, s.p999 / 1e3, s.max / 1e3);
  return b;
}

}  // namespace

std::string WriteReport(const ReportOptions& o) {
  if (o.inputs.empty() || o.inputs.size() > 2) {
    throw std::runtime_error("give one or two latency recordings");
  }
  std::vector<Recording> recs;
  for (const auto& in : o.inputs) recs.push_back(Read(in));
  bool synced = o.clocks == ClockSync::kSynchronised;
  std::string sync_reason = "told so (--clocks synchronised)";
  if (o.clocks == ClockSync::kAuto) {
    synced = recs.size() == 2 ? recs[0].host == recs[1].host && !recs[0].host.empty()
                              : !recs[0].host.empty();
    sync_reason = synced ? "both sides ran on host '" + recs[0].host + "' (one clock)"
                         : "the sides ran on different hosts: give --clocks synchronised when "
                           "they are synchronised by PTP or chrony";
  } else if (o.clocks == ClockSync::kUnsynchronised) {
    sync_reason = "told so (--clocks unsynchronised)";
  }
  std::filesystem::create_directories(o.output_dir);
  std::ostringstream text, json, pct;
  text << "Latency report (" << recs.size() << " recording" << (recs.size() > 1 ? "s" : "") << ", "
       << recs[0].mode << ")\n"
       << "One-way delays: " << (synced ? "shown" : "not shown") << ": " << sync_reason << "\n\n";
  text << "metric [us]                           count       p50       p90       p99     p99.9     "
          "   max\n";
  pct << "side,metric,count,p50_us,p90_us,p99_us,p999_us,max_us,mean_us\n";
  json << "{\n  \"clocks_synchronised\": " << (synced ? "true" : "false")
       << ",\n  \"clock_sync_reason\": \"" << sync_reason << "\",\n  \"sides\": [\n";
  for (std::size_t k = 0; k < recs.size(); ++k) {
    Recording& r = recs[k];
    const std::string side = r.side.empty() ? "side" + std::to_string(k + 1) : r.side;
    std::map<std::string, Summary> m;
    m["round_trip"] = Summarize(r.rtt);
    m["clock_offset_abs"] = [&] {
      std::vector<std::int64_t> a;
      for (auto x : r.offset) a.push_back(x < 0 ? -x : x);
      return Summarize(a);
    }();
    if (synced) {
      m["one_way_" + side + "_to_peer"] = Summarize(r.forward);  // t2 - t1
      m["one_way_peer_to_" + side] = Summarize(r.backward);      // t4 - t3
    }
    const LoopHist loop = ReadLoop(r.path);
    m["loop_wakeup_latency"] = FromHistogram(loop.wakeup);
    m["loop_compute_time"] = FromHistogram(loop.compute);
    m["sample_age_at_use"] = FromHistogram(loop.age);
    json << "    {\"side\": \"" << side << "\", \"file\": \"" << r.path
         << "\", \"rate_hz\": " << r.rate_hz << ", \"received\": " << r.stream.received()
         << ", \"lost\": " << r.stream.lost() << ", \"loss_fraction\": " << r.stream.loss_fraction()
         << ", \"duplicates\": " << r.stream.duplicates()
         << ", \"reordered\": " << r.stream.reordered()
         << ", \"jitter_us\": " << r.stream.jitter_ns() / 1e3;
    for (auto& [name, s] : m) {
      json << ",\n      \"" << name << "\": " << SummaryJson(s);
      char line[256];
      std::snprintf(line, sizeof(line), "%s,%s,%zu,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f\n", side.c_str(),
                    name.c_str(), s.count, s.p50 / 1e3, s.p90 / 1e3, s.p99 / 1e3, s.p999 / 1e3,
                    s.max / 1e3, s.mean / 1e3);
      pct << line;
      text << Row(side + " " + name, s);
    }
    // The round-trip histogram, as in rtt-histogram-<side>.csv.
    json << ",\n      \"round_trip_histogram\": [";
    {
      std::vector<std::int64_t> sorted = r.rtt;
      std::sort(sorted.begin(), sorted.end());
      std::istringstream h(HistogramCsv(sorted, o.histogram_bins));
      std::string hl;
      std::getline(h, hl);  // header
      bool first = true;
      while (std::getline(h, hl)) {
        double lo = 0, hi = 0;
        unsigned long long count = 0;
        if (std::sscanf(hl.c_str(), "%lf,%lf,%llu", &lo, &hi, &count) != 3) continue;
        char b[96];
        std::snprintf(b, sizeof(b), "%s{\"from_us\": %.3f, \"to_us\": %.3f, \"count\": %llu}",
                      first ? "" : ", ", lo, hi, count);
        json << b;
        first = false;
      }
    }
    json << "]}" << (k + 1 < recs.size() ? "," : "") << "\n";
    char line[256];
    std::snprintf(
        line, sizeof(line),
        "%s: %llu samples received, %llu lost (%.3f%%), %llu duplicates, %llu "
        "reordered, RFC 3550 jitter %.1f us\n",
        side.c_str(), static_cast<unsigned long long>(r.stream.received()),
        static_cast<unsigned long long>(r.stream.lost()), 100.0 * r.stream.loss_fraction(),
        static_cast<unsigned long long>(r.stream.duplicates()),
        static_cast<unsigned long long>(r.stream.reordered()), r.stream.jitter_ns() / 1e3);
    text << line;
    std::vector<std::int64_t> sorted = r.rtt;
    std::sort(sorted.begin(), sorted.end());
    std::ofstream hist(o.output_dir + "/rtt-histogram-" + side + ".csv");
    hist << HistogramCsv(sorted, o.histogram_bins);
  }
  json << "  ]\n}\n";
  std::ofstream(o.output_dir + "/latency.json") << json.str();
  std::ofstream(o.output_dir + "/latency-percentiles.csv") << pct.str();
  std::ofstream(o.output_dir + "/latency.txt") << text.str();
  return text.str();
}

}  // namespace hapnet::latency
