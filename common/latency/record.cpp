#include "hapnet/latency/record.hpp"

#include <charconv>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace hapnet::latency {
namespace {

constexpr const char* kColumns = "peer_seq,echo_seq,t1_ns,t2_ns,t3_ns,t4_ns,rtt_ns";

std::int64_t Cell(const std::string& file, long line, int column, std::string_view text) {
  std::int64_t v = 0;
  auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || p != text.data() + text.size()) {
    throw std::runtime_error(file + ":" + std::to_string(line) + ":" + std::to_string(column) +
                             ": not an integer: '" + std::string(text) + "'");
  }
  return v;
}

}  // namespace

void LatencyRecord::Write(const std::string& path, const RecordHeader& h) const {
  std::ofstream out(path);
  out << "# side: " << h.side << "\n# host: " << h.host << "\n# rate_hz: " << h.rate_hz
      << "\n# mode: " << h.mode << "\n# sample_bytes: " << h.sample_bytes << "\n"
      << kColumns << "\n";
  for (std::size_t i = 0; i < count_; ++i) {
    const RecordRow& r = rows_[i];
    out << r.peer_sequence << ',' << r.echo_sequence << ',' << r.t1 << ',' << r.t2 << ',' << r.t3
        << ',' << r.t4 << ',' << r.round_trip << '\n';
  }
  if (!out) throw std::runtime_error(path + ": cannot write the latency recording");
}

RecordFile ReadLatencyRecord(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the latency recording");
  RecordFile f;
  std::string line;
  long n = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    if (line[0] == '#') {
      const auto colon = line.find(':');
      if (colon == std::string::npos || colon < 2 || colon + 2 > line.size()) continue;
      const std::string key = line.substr(2, colon - 2), value = line.substr(colon + 2);
      if (key == "side") f.header.side = value;
      if (key == "host") f.header.host = value;
      if (key == "mode") f.header.mode = value;
      if (key == "rate_hz") f.header.rate_hz = std::atof(value.c_str());
      if (key == "sample_bytes") f.header.sample_bytes = std::atoi(value.c_str());
      continue;
    }
    if (!header) {
      if (line != kColumns) {
        throw std::runtime_error(path + ":" + std::to_string(n) +
                                 ": not a hapnet latency recording (header '" + line + "')");
      }
      header = true;
      continue;
    }
    std::int64_t v[7];
    int cells = 0;
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = line.find(',', start);
      const std::string_view cell(line.data() + start,
                                  (comma == std::string::npos ? line.size() : comma) - start);
      if (cells < 7) v[cells] = Cell(path, n, cells + 1, cell);
      ++cells;
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (cells != 7) {
      throw std::runtime_error(path + ":" + std::to_string(n) + ": expected 7 cells, got " +
                               std::to_string(cells));
    }
    f.rows.push_back({static_cast<std::uint64_t>(v[0]), static_cast<std::uint64_t>(v[1]), v[2],
                      v[3], v[4], v[5], v[6]});
  }
  if (!header) throw std::runtime_error(path + ": empty latency recording (no header)");
  return f;
}

std::string LoopHistogramPath(const std::string& record_path) {
  const std::filesystem::path p(record_path);
  return (p.parent_path() / (p.stem().string() + "-loop" + p.extension().string())).string();
}

void WriteLoopHistograms(const std::string& path, const std::string& side, double rate_hz,
                         const LatencyHistogram& wakeup, const LatencyHistogram& compute,
                         const LatencyHistogram& peer_age) {
  std::ofstream loop(path);
  loop << "# side: " << side << "\n# rate_hz: " << rate_hz
       << "\nbin_start_us,wakeup_latency,compute_time,peer_age\n";
  const auto& w = wakeup.bins();
  const auto& c = compute.bins();
  const auto& a = peer_age.bins();
  for (std::size_t i = 0; i < w.size(); ++i) {
    if (w[i] == 0 && c[i] == 0 && a[i] == 0) continue;
    loop << LatencyHistogram::BinStartNs(i) / 1000 << ',' << w[i] << ',' << c[i] << ',' << a[i]
         << '\n';
  }
  if (!loop) throw std::runtime_error(path + ": cannot write the loop-timing histograms");
}

}  // namespace hapnet::latency
