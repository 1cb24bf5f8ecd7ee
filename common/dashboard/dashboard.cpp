#include "hapnet/dashboard/dashboard.hpp"

#include <httplib.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <thread>

#include "hapnet/analysis/summary.hpp"
#include "hapnet/config/files.hpp"
#include "hapnet/control/supervisor.hpp"

namespace hapnet::dashboard {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

bool IsLoopback(const std::string& a) {
  return a == "127.0.0.1" || a == "::1" || a == "localhost" || a.rfind("127.", 0) == 0;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("dashboard: cannot read " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Rows of `stride` doubles, oldest first, kept in blocks of kRows rows. Blocks dropped at the
/// front are kept for reuse, so a steady stream allocates nothing and nothing is ever copied.
/// Row[0] is the time, increasing.
class RowBlocks {
 public:
  static constexpr std::size_t kRows = 4096;
  RowBlocks(std::size_t stride, std::size_t max_rows) : stride_(stride), max_rows_(max_rows) {}
  void Push(const double* row) {
    if (tail_ == kRows) {
      blocks_.push_back(TakeBlock());
      tail_ = 0;
    }
    std::copy(row, row + stride_, blocks_.back().get() + tail_ * stride_);
    ++tail_;
    while (size() > max_rows_) PopFront();
  }
  void DropBefore(double t) {
    while (size() > 0 && Row(0)[0] < t) PopFront();
  }
  std::size_t size() const noexcept {
    return blocks_.empty() ? 0 : blocks_.size() * kRows - head_ - (kRows - tail_);
  }
  const double* Row(std::size_t i) const noexcept {
    i += head_;
    return blocks_[i / kRows].get() + (i % kRows) * stride_;
  }

 private:
  void PopFront() {
    if (++head_ == kRows) {
      spare_.push_back(std::move(blocks_.front()));
      blocks_.pop_front();
      head_ = 0;
      if (blocks_.empty()) tail_ = kRows;
    }
  }
  std::unique_ptr<double[]> TakeBlock() {
    if (spare_.empty()) return std::make_unique_for_overwrite<double[]>(kRows * stride_);
    std::unique_ptr<double[]> b = std::move(spare_.back());
    spare_.pop_back();
    return b;
  }
  std::size_t stride_, max_rows_;
  std::deque<std::unique_ptr<double[]>> blocks_;
  std::vector<std::unique_ptr<double[]>> spare_;
  std::size_t head_ = 0, tail_ = kRows;
};

/// The history's memory limit: at most this much for the CSV download. [bytes]
constexpr std::size_t kHistoryMaxBytes = std::size_t{512} << 20;

/// Pairs that FeedPair gathers before it hands them to the history.
constexpr std::size_t kFlushRows = 512;
/// Pairs between two looks at the clock for a frame (a power of two).
constexpr std::uint64_t kFrameCheckPairs = 16;

}  // namespace

DashboardOptions ReadDashboard(config::MapReader& d, const std::string& file) {
  DashboardOptions o;
  o.address = d.String("address", o.address);
  o.port = static_cast<int>(d.Number("port", -1, config::Range{-1, 65535, true}));
  o.token = d.String("token", "");
  o.update_hz = d.Number("update_hz", o.update_hz, config::Range{1, 200, true});
  o.history_s = d.Number("history_s", o.history_s, config::Range{1, 600, true});
  o.web_root = config::RelativeTo(file, d.String("web_root", ""));
  if (!IsLoopback(o.address) && o.port >= 0 && o.token.empty()) {
    d.Fail("token", "binding the dashboard to " + o.address +
                        " (not loopback) needs an access token: give dashboard.token");
  }
  d.Finish();
  return o;
}

void ParseHttpAddress(const std::string& text, DashboardOptions& o) {
  std::string host = o.address, port = text;
  if (!text.empty() && text.front() == '[') {
    const auto close = text.find("]:");
    if (close == std::string::npos) {
      throw std::invalid_argument("--http '" + text + "': expected [v6-address]:port");
    }
    host = text.substr(1, close - 1);
    port = text.substr(close + 2);
  } else if (const auto colon = text.rfind(':'); colon != std::string::npos) {
    host = text.substr(0, colon);
    port = text.substr(colon + 1);
  }
  std::size_t used = 0;
  int p = -1;
  try {
    p = std::stoi(port, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (port.empty() || used != port.size() || p < 0 || p > 65535 || host.empty()) {
    throw std::invalid_argument("--http '" + text +
                                "': expected ADDRESS:PORT with a port of 0 (any free) to 65535");
  }
  o.address = host;
  o.port = p;
}

void CheckDashboard(const DashboardOptions& o) {
  if (!o.enabled()) return;
  if (!IsLoopback(o.address) && o.token.empty()) {
    throw std::invalid_argument("the dashboard on " + o.address +
                                " (not loopback) needs an access token (--http-token or "
                                "dashboard.token); the page would be open to the network");
  }
  if (!(o.update_hz >= 1 && o.update_hz <= 200)) {
    throw std::invalid_argument("dashboard update_hz must be in [1, 200]");
  }
  if (!(o.history_s >= 1 && o.history_s <= 600)) {
    throw std::invalid_argument("dashboard history_s must be in [1, 600]");
  }
}

struct Dashboard::Impl {
  DashboardOptions o;
  std::mutex layout_mu;  // its phase labels: the analyzer sets them, the server reads them
  Layout layout;
  int n = 0;
  std::string web_root, chart_js;
  httplib::Server server;
  std::thread thread;
  int bound_port = 0;
  std::atomic<bool> stopping{false};
  std::atomic<bool> listen_returned{false};
  const Clock::time_point start = Clock::now();

  // The newest frame: the analyzer swaps it in (try-lock), the streams wait for it.
  std::mutex frame_mu;
  std::condition_variable frame_cv;
  std::shared_ptr<const std::string> frame;
  std::uint64_t frame_seq = 0;
  std::atomic<std::uint64_t> frames{0};
  Clock::time_point next_frame = Clock::now();

  // The analyzer thread's own state.
  std::array<NodeView, 2> nodes{};
  std::deque<json> events;
  std::string events_text = "[]";  // events as JSON, made again only when one is added
  json doc = json::object();       // the newest frame but its events (Publish)
  std::uint64_t event_id = 0;
  std::uint64_t rows = 0;
  // The newest pair, copied in by FeedPair (no allocation once sized), made JSON by Publish.
  bool have_pair = false;
  record::RecordingRow last_row;
  std::string last_label;
  analysis::PairModes last_modes;
  std::array<double, record::kPairExtraColumns> last_extras{};
  // Per-mode tracking over the current phase segment: sums of (X_m - X_s)^2 and (F_m + F_s)^2.
  std::string segment_label;
  std::vector<double> segment_sq_x, segment_sq_f;
  long segment_rows = 0;
  std::array<std::uint64_t, 2> rate_count{};
  std::array<Clock::time_point, 2> rate_since{};
  std::array<double, 2> rate_hz{};

  // History for the CSV, rows of [t, x_m, x_s, f_m, f_s, label index, the pair's extra columns
  // (record::PairExtraColumns)]: the
  // analyzer appends under a try-lock, else to pending.
  std::size_t stride = 0;
  std::mutex history_mu;
  std::unique_ptr<RowBlocks> history;
  std::vector<double> pending;
  std::vector<std::string> labels;  // label index -> label (the analyzer thread adds)
  std::mutex labels_mu;

  std::size_t LabelIndex(const std::string& label) {
    for (std::size_t i = 0; i < labels.size(); ++i) {
      if (labels[i] == label) return i;
    }
    std::lock_guard<std::mutex> lock(labels_mu);
    labels.push_back(label);
    return labels.size() - 1;
  }

  bool Authorized(const httplib::Request& req) const {
    if (o.token.empty()) return true;
    if (req.has_param("token") && req.get_param_value("token") == o.token) return true;
    return req.get_header_value("Authorization") == "Bearer " + o.token;
  }

  void ServeFile(httplib::Response& res, const std::string& path, const char* type) const {
    try {
      res.set_content(ReadFile(path), type);
    } catch (const std::exception& e) {
      res.status = 500;
      res.set_content(e.what(), "text/plain");
    }
  }

  json LayoutJson() {
    std::lock_guard<std::mutex> lock(layout_mu);
    return json{{"axes", n},
                {"angles_deg", layout.angles_deg},
                {"mode_names", layout.mode_names},
                {"phases", layout.phase_labels},
                {"update_hz", o.update_hz},
                {"history_s", o.history_s}};
  }

  std::string HistoryCsv(double seconds) {
    std::vector<double> flat;
    {
      std::lock_guard<std::mutex> lock(history_mu);
      const std::size_t count = history->size();
      if (count > 0) {
        const double from = history->Row(count - 1)[0] - seconds;
        std::size_t first = 0;
        while (first < count && history->Row(first)[0] < from) ++first;
        flat.reserve((count - first) * stride);
        for (std::size_t i = first; i < count; ++i) {
          flat.insert(flat.end(), history->Row(i), history->Row(i) + stride);
        }
      }
    }
    std::vector<std::string> names;
    {
      std::lock_guard<std::mutex> lock(labels_mu);
      names = labels;
    }
    bool with_phase;
    {
      std::lock_guard<std::mutex> lock(layout_mu);
      with_phase = !layout.phase_labels.empty();
    }
    std::string out = record::RecordingHeader(layout.recording_metadata, n, with_phase,
                                              record::PairExtraColumns());
    out.reserve(out.size() + flat.size() * 14);
    record::RecordingRow row;
    row.master_position_m.resize(n);
    row.slave_position_m.resize(n);
    row.master_force_N.resize(n);
    row.slave_force_N.resize(n);
    for (std::size_t at = 0; at + stride <= flat.size(); at += stride) {
      const double* r = flat.data() + at;
      row.t_s = r[0];
      for (int i = 0; i < n; ++i) {
        row.master_position_m(i) = r[1 + i];
        row.slave_position_m(i) = r[1 + n + i];
        row.master_force_N(i) = r[1 + 2 * n + i];
        row.slave_force_N(i) = r[1 + 3 * n + i];
      }
      const auto label_index = static_cast<std::size_t>(r[1 + 4 * n]);
      const std::string_view label =
          label_index < names.size() ? std::string_view(names[label_index]) : std::string_view();
      record::AppendRow(out, row, n, with_phase ? &label : nullptr, r + 2 + 4 * n,
                        record::kPairExtraColumns);
    }
    return out;
  }

  void Routes() {
    server.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      // The page's own files hold no data; everything with data needs the token.
      static const char* const kPublic[] = {"/", "/app.js", "/style.css", "/chart.js"};
      for (const char* p : kPublic) {
        if (req.path == p) return httplib::Server::HandlerResponse::Unhandled;
      }
      if (Authorized(req)) return httplib::Server::HandlerResponse::Unhandled;
      res.status = 401;
      res.set_content("hapnet dashboard: wrong or missing access token\n", "text/plain");
      return httplib::Server::HandlerResponse::Handled;
    });
    server.Get("/", [this](const httplib::Request&, httplib::Response& res) {
      ServeFile(res, web_root + "/index.html", "text/html; charset=utf-8");
    });
    server.Get("/app.js", [this](const httplib::Request&, httplib::Response& res) {
      ServeFile(res, web_root + "/app.js", "text/javascript");
    });
    server.Get("/style.css", [this](const httplib::Request&, httplib::Response& res) {
      ServeFile(res, web_root + "/style.css", "text/css");
    });
    server.Get("/chart.js", [this](const httplib::Request&, httplib::Response& res) {
      ServeFile(res, chart_js, "text/javascript");
    });
    server.Get("/layout", [this](const httplib::Request&, httplib::Response& res) {
      res.set_content(LayoutJson().dump(), "application/json");
    });
    server.Get("/frame", [this](const httplib::Request&, httplib::Response& res) {
      std::shared_ptr<const std::string> f;
      {
        std::lock_guard<std::mutex> lock(frame_mu);
        f = frame;
      }
      res.set_content(f ? *f : std::string("{}"), "application/json");
    });
    server.Get("/history.csv", [this](const httplib::Request& req, httplib::Response& res) {
      double seconds = o.history_s;
      if (req.has_param("seconds")) {
        try {
          seconds = std::clamp(std::stod(req.get_param_value("seconds")), 0.0, o.history_s);
        } catch (const std::exception&) {
          res.status = 400;
          res.set_content("seconds: not a number\n", "text/plain");
          return;
        }
      }
      res.set_header("Content-Disposition", "attachment; filename=\"hapnet-last-" +
                                                std::to_string(static_cast<int>(seconds)) +
                                                "s.csv\"");
      res.set_content(HistoryCsv(seconds), "text/csv");
    });
    server.Get("/events", [this](const httplib::Request&, httplib::Response& res) {
      res.set_header("Cache-Control", "no-cache");
      auto last = std::make_shared<std::uint64_t>(0);
      res.set_chunked_content_provider(
          "text/event-stream", [this, last](std::size_t, httplib::DataSink& sink) {
            std::shared_ptr<const std::string> f;
            {
              std::unique_lock<std::mutex> lock(frame_mu);
              frame_cv.wait_for(lock, std::chrono::seconds(1),
                                [&] { return stopping.load() || frame_seq != *last; });
              if (stopping.load()) return false;
              if (frame_seq != *last) {
                *last = frame_seq;
                f = frame;
              }
            }
            // Always the newest frame: a slow browser skips frames, it never queues them.
            const std::string msg = f ? "data: " + *f + "\n\n" : std::string(": idle\n\n");
            return sink.write(msg.data(), msg.size());
          });
    });
  }

  /// Builds and swaps in a frame (the last pair, both nodes, the events), at most update_hz
  /// unless @p now_anyway (a new event goes out at once).
  void Publish(Clock::time_point now, bool now_anyway = false) {
    if (now < next_frame && !now_anyway) return;
    json& node_list = doc["nodes"];
    if (!node_list.is_array()) node_list = json::array({json::object(), json::object()});
    for (int k = 0; k < 2; ++k) {
      const NodeView& v = nodes[k];
      json& j = node_list[static_cast<std::size_t>(k)];
      j["seen"] = v.seen;
      SetText(j["state"],
              control::CouplingStateName(static_cast<control::CouplingState>(v.coupling_state)));
      SetText(j["reason"], control::SafeReasonName(static_cast<control::SafeReason>(v.reason)));
      j["round_trip_us"] = v.round_trip_us;
      j["age_ms"] = v.age_ms;
      j["lost"] = v.lost;
      j["sequence"] = v.sequence;
      j["rate_hz"] = rate_hz[k];
    }
    if (have_pair) UpdatePair();
    doc["rows"] = rows;
    doc["event_count"] = event_id;
    // The event list (up to 200) changes rarely: its text is spliced in as the last member,
    // where serialising it for every frame was most of a frame's cost.
    std::string dumped = doc.dump();
    dumped.pop_back();
    dumped += ",\"events\":";
    dumped += events_text;
    dumped += '}';
    auto text = std::make_shared<const std::string>(std::move(dumped));
    if (std::unique_lock<std::mutex> lock(frame_mu, std::try_to_lock); lock.owns_lock()) {
      frame = std::move(text);
      ++frame_seq;
      frames.fetch_add(1);
      // From the deadline, not from now: the analysis thread calls in 1 ms steps, and counting
      // from now lost up to a step per frame (35-45 frames a second at 50 Hz). A frame late by
      // more than a period starts the schedule afresh rather than bursting to catch up.
      const auto period = std::chrono::duration_cast<Clock::duration>(
          std::chrono::duration<double>(1.0 / o.update_hz));
      if (now >= next_frame) next_frame += period;  // an event's early frame keeps the schedule
      if (next_frame <= now) next_frame = now + period;
      lock.unlock();
      frame_cv.notify_all();
    }
  }

  // The frame is one document updated in place from frame to frame: its members keep their
  // storage, where building it afresh allocated for every value.
  static void SetVector(json& a, const AxisVector& v, int count) {
    if (!a.is_array()) a = json::array();
    auto& values = a.get_ref<json::array_t&>();
    values.resize(static_cast<std::size_t>(count));
    for (int i = 0; i < count; ++i) values[static_cast<std::size_t>(i)] = v(i);
  }
  static void SetText(json& j, std::string_view text) {
    if (!j.is_string() || j.get_ref<const std::string&>() != text) j = std::string(text);
  }

  void UpdatePair() {
    auto side = [this](json& j, const modal::SideModes& s) {
      SetVector(j["x"], s.position_modes_m, n);
      SetVector(j["f"], s.force_modes_N, n);
      j["thd_x"] = s.thd_position;
      j["thd_f"] = s.thd_force;
      SetVector(j["content_x"], s.content_position, n);
      SetVector(j["content_f"], s.content_force, n);
    };
    doc["t_s"] = last_row.t_s;
    SetText(doc["phase"], last_label);
    doc["m_seq"] = last_extras[0];
    doc["s_seq"] = last_extras[1];
    SetVector(doc["mx"], last_row.master_position_m, n);
    SetVector(doc["sx"], last_row.slave_position_m, n);
    SetVector(doc["mf"], last_row.master_force_N, n);
    SetVector(doc["sf"], last_row.slave_force_N, n);
    side(doc["master"], last_modes.master);
    side(doc["slave"], last_modes.slave);
    UpdateTracking(doc["tracking"]);
  }

  // RMS per mode of X_m - X_s [m] and F_m + F_s [N] since the current phase began.
  void UpdateTracking(json& t) const {
    json& x = t["rms_x_m"];
    json& f = t["rms_f_N"];
    if (!x.is_array()) x = json::array();
    if (!f.is_array()) f = json::array();
    auto& xs = x.get_ref<json::array_t&>();
    auto& fs = f.get_ref<json::array_t&>();
    xs.resize(static_cast<std::size_t>(n));
    fs.resize(static_cast<std::size_t>(n));
    const double count = segment_rows > 0 ? static_cast<double>(segment_rows) : 1.0;
    for (int j = 0; j < n; ++j) {
      const auto u = static_cast<std::size_t>(j);
      xs[u] = segment_rows > 0 ? json(std::sqrt(segment_sq_x[u] / count)) : json(nullptr);
      fs[u] = segment_rows > 0 ? json(std::sqrt(segment_sq_f[u] / count)) : json(nullptr);
    }
    SetText(t["phase"], segment_label);
    t["rows"] = segment_rows;
  }

  void AddTracking(const std::string& label, const analysis::PairModes& pm) {
    if (label != segment_label || segment_sq_x.size() != static_cast<std::size_t>(n)) {
      segment_label = label;
      segment_sq_x.assign(static_cast<std::size_t>(n), 0.0);
      segment_sq_f.assign(static_cast<std::size_t>(n), 0.0);
      segment_rows = 0;
    }
    if (analysis::AddModeErrors(pm, segment_sq_x, segment_sq_f)) ++segment_rows;
  }

  void AddEvent(int side, const NodeView& v, double t_s) {
    events.push_back(
        json{{"id", ++event_id},
             {"t_s", t_s},
             {"side", side == 0 ? "master" : "slave"},
             {"state",
              control::CouplingStateName(static_cast<control::CouplingState>(v.coupling_state))},
             {"reason", control::SafeReasonName(static_cast<control::SafeReason>(v.reason))}});
    while (events.size() > 200) events.pop_front();
    events_text = json(events).dump();
  }
};

Dashboard::Dashboard(const DashboardOptions& options, Layout layout)
    : impl_(std::make_unique<Impl>()) {
  CheckDashboard(options);
  Impl& m = *impl_;
  m.o = options;
  m.layout = std::move(layout);
  m.n = static_cast<int>(m.layout.angles_deg.size());
  m.stride = static_cast<std::size_t>(1 + 4 * m.n + 1 + record::kPairExtraColumns);
  // Rows for history_s at up to 20 kHz, within kHistoryMaxBytes, allocated as they come.
  m.history = std::make_unique<RowBlocks>(
      m.stride, std::min(static_cast<std::size_t>(options.history_s * 20000.0),
                         kHistoryMaxBytes / (m.stride * sizeof(double))));
  m.pending.reserve(kFlushRows * m.stride);
  m.web_root = !options.web_root.empty()
                   ? options.web_root
                   : config::DataPath("dashboard", HAPNET_DASHBOARD_SOURCE_DIR);
  if (m.web_root.empty() || !config::FileExists(m.web_root + "/index.html")) {
    throw std::runtime_error("dashboard: its page (index.html) is not in '" + m.web_root +
                             "' (give dashboard.web_root, or HAPNET_DATA_DIR)");
  }
  m.chart_js = HAPNET_CHART_JS;
  if (!config::FileExists(m.chart_js)) {
    throw std::runtime_error("dashboard: Chart.js is not at " + m.chart_js +
                             " (apt install libjs-chart.js)");
  }
  m.server.new_task_queue = [] { return new httplib::ThreadPool(8); };
  m.Routes();
  m.bound_port = options.port == 0
                     ? m.server.bind_to_any_port(options.address)
                     : (m.server.bind_to_port(options.address, options.port) ? options.port : -1);
  if (m.bound_port <= 0) {
    throw std::runtime_error("dashboard: cannot listen on " + options.address + ":" +
                             std::to_string(options.port) + " (in use, or not an address here)");
  }
  m.thread = std::thread([&m] {
    m.server.listen_after_bind();
    m.listen_returned.store(true);
  });
  // stop() before the listening loop runs would be lost, and the destructor would wait forever.
  while (!m.server.is_running() && !m.listen_returned.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (m.listen_returned.load()) {
    m.thread.join();
    throw std::runtime_error("dashboard: the HTTP server stopped at once on " + options.address);
  }
}

Dashboard::~Dashboard() {
  Impl& m = *impl_;
  m.stopping.store(true);
  m.frame_cv.notify_all();
  m.server.stop();
  if (m.thread.joinable()) m.thread.join();
}

std::string Dashboard::url() const {
  const Impl& m = *impl_;
  const bool v6 = m.o.address.find(':') != std::string::npos;
  std::string u = "http://" + (v6 ? "[" + m.o.address + "]" : m.o.address) + ":" +
                  std::to_string(m.bound_port) + "/";
  if (!m.o.token.empty()) u += "?token=" + m.o.token;
  return u;
}

std::uint64_t Dashboard::frames() const noexcept { return impl_->frames.load(); }

void Dashboard::FeedNode(int side, const NodeView& view) {
  Impl& m = *impl_;
  const int k = side & 1;
  NodeView& old = m.nodes[k];
  const Clock::time_point now = Clock::now();
  const double t_s = std::chrono::duration<double>(now - m.start).count();
  const bool event =
      !old.seen || old.coupling_state != view.coupling_state ||
      (view.coupling_state == static_cast<std::uint8_t>(control::CouplingState::kSafe) &&
       old.reason != view.reason);
  if (event) m.AddEvent(k, view, t_s);
  old = view;
  old.seen = true;
  m.rate_count[k] += view.samples;
  const double window_s = std::chrono::duration<double>(now - m.rate_since[k]).count();
  if (window_s >= 1.0) {
    m.rate_hz[k] = m.rate_since[k] == Clock::time_point{}
                       ? 0.0
                       : static_cast<double>(m.rate_count[k]) / window_s;
    m.rate_count[k] = 0;
    m.rate_since[k] = now;
  }
  m.Publish(now, event);
}

void Dashboard::FeedPair(const record::RecordingRow& row, const std::string& label,
                         const analysis::PairModes& pm,
                         const double extras[record::kPairExtraColumns]) {
  Impl& m = *impl_;
  ++m.rows;
  // Straight into the rows pending for the history (its capacity is kept from flush to flush).
  const std::size_t at = m.pending.size();
  m.pending.resize(at + m.stride);
  double* r = m.pending.data() + at;
  r[0] = row.t_s;
  const int n = m.n;
  const auto un = static_cast<std::size_t>(n);
  std::copy_n(row.master_position_m.data(), un, r + 1);
  std::copy_n(row.slave_position_m.data(), un, r + 1 + n);
  std::copy_n(row.master_force_N.data(), un, r + 1 + 2 * n);
  std::copy_n(row.slave_force_N.data(), un, r + 1 + 3 * n);
  r[1 + 4 * n] = static_cast<double>(m.LabelIndex(label));
  std::copy(extras, extras + record::kPairExtraColumns, r + 2 + 4 * n);
  m.AddTracking(label, pm);
  m.have_pair = true;
  m.last_row = row;
  m.last_label = label;
  m.last_modes = pm;
  std::copy(extras, extras + record::kPairExtraColumns, m.last_extras.begin());
  // Pairs come in bursts of a batch, frames at update_hz: the clock is read every few pairs
  // (and for the first), and FlushPending() looks once more after a burst.
  if ((m.rows & (kFrameCheckPairs - 1)) == 1) m.Publish(Clock::now());
  // Into the history in blocks (the caller flushes the rest once per wakeup): a lock per row
  // was a sixth of the analyzer's time at 10 kHz.
  if (m.pending.size() >= kFlushRows * m.stride) FlushPending();
}

void Dashboard::FlushPending() {
  Impl& m = *impl_;
  if (m.pending.empty()) return;
  // Never waits for a download: the rows stay pending until the history is free.
  if (std::unique_lock<std::mutex> lock(m.history_mu, std::try_to_lock); lock.owns_lock()) {
    for (std::size_t at = 0; at < m.pending.size(); at += m.stride) {
      m.history->Push(m.pending.data() + at);
    }
    const double newest_t_s = m.pending[m.pending.size() - m.stride];
    m.pending.clear();
    m.history->DropBefore(newest_t_s - m.o.history_s);
  }
  m.Publish(Clock::now());
}

void Dashboard::SetPhaseLabels(const std::vector<std::string>& labels) {
  Impl& m = *impl_;
  std::lock_guard<std::mutex> lock(m.layout_mu);
  m.layout.phase_labels = labels;
}

}  // namespace hapnet::dashboard
