// The dashboard without a browser: its options, its routes over real HTTP (cpp-httplib's
// client), its frames and its CSV against the recording's format.
#include "hapnet/dashboard/dashboard.hpp"

#include <gtest/gtest.h>
#include <httplib.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "hapnet/modal/dfs.hpp"
#include "hapnet/modal/indices.hpp"

namespace {

using hapnet::dashboard::Dashboard;
using hapnet::dashboard::DashboardOptions;

TEST(DashboardOptions, ParsesHttpAddresses) {
  DashboardOptions o;
  hapnet::dashboard::ParseHttpAddress("127.0.0.1:8080", o);
  EXPECT_EQ(o.address, "127.0.0.1");
  EXPECT_EQ(o.port, 8080);
  hapnet::dashboard::ParseHttpAddress("[::1]:0", o);
  EXPECT_EQ(o.address, "::1");
  EXPECT_EQ(o.port, 0);
  hapnet::dashboard::ParseHttpAddress("9000", o);
  EXPECT_EQ(o.address, "::1");
  EXPECT_EQ(o.port, 9000);
  for (const char* bad : {"host:", "host:http", "1.2.3.4:70000", "[::1]8080", ":-1"}) {
    EXPECT_THROW(hapnet::dashboard::ParseHttpAddress(bad, o), std::invalid_argument) << bad;
  }
}

TEST(DashboardOptions, RefusesAnOpenBindingWithoutAToken) {
  DashboardOptions o;
  o.address = "0.0.0.0";
  o.port = 8080;
  try {
    hapnet::dashboard::CheckDashboard(o);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("access token"), std::string::npos) << e.what();
  }
  o.token = "secret";
  EXPECT_NO_THROW(hapnet::dashboard::CheckDashboard(o));
  o.address = "127.0.0.1";
  o.token.clear();
  EXPECT_NO_THROW(hapnet::dashboard::CheckDashboard(o));
}

TEST(DashboardOptions, TheConfigSectionNamesTheMissingToken) {
  const std::string file = "analyzer.yaml";
  auto root = hapnet::config::MapReader::LoadString("dashboard: {address: 0.0.0.0, port: 1}", file);
  auto d = root.Map("dashboard");
  try {
    (void)hapnet::dashboard::ReadDashboard(d, file);
    FAIL() << "no error";
  } catch (const hapnet::config::ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("analyzer.yaml"), std::string::npos) << what;
    EXPECT_NE(what.find("token"), std::string::npos) << what;
  }
}

class DashboardServer : public ::testing::Test {
 protected:
  static constexpr int kAxes = 5;
  void SetUp() override {
    DashboardOptions o;
    o.port = 0;
    o.token = "tok";
    o.update_hz = 200;
    o.history_s = 2;
    hapnet::dashboard::Layout layout;
    layout.angles_deg = {-100, 25, 70, 110, 150};
    layout.mode_names = {"a0", "a1", "b1", "a2", "b2"};
    layout.phase_labels = {"free", "grasp"};
    layout.recording_metadata = {{"angles_deg", "-100,25,70,110,150"}};
    dash_ = std::make_unique<Dashboard>(o, layout);
    const std::string url = dash_->url();
    port_ = std::stoi(url.substr(url.rfind(':') + 1));
  }
  httplib::Client Client() const { return httplib::Client("127.0.0.1", port_); }
  /// Analyses @p row's both sides into @p pm with the fixture's layout.
  void Analyze(const hapnet::record::RecordingRow& row, hapnet::analysis::PairModes& pm) {
    analyzer_.Analyze(row.master_position_m, row.master_force_N, pm.master);
    analyzer_.Analyze(row.slave_position_m, row.slave_force_N, pm.slave);
  }

  hapnet::modal::ModalAnalyzer analyzer_{
      hapnet::modal::DfsTransform::FromDegrees(std::vector<double>{-100, 25, 70, 110, 150})};
  std::unique_ptr<Dashboard> dash_;
  int port_ = 0;
};

TEST_F(DashboardServer, DataNeedsTheTokenThePageDoesNot) {
  auto c = Client();
  EXPECT_EQ(c.Get("/layout")->status, 401);
  EXPECT_EQ(c.Get("/layout?token=wrong")->status, 401);
  EXPECT_EQ(c.Get("/history.csv")->status, 401);
  auto ok = c.Get("/layout?token=tok");
  ASSERT_EQ(ok->status, 200);
  const auto layout = nlohmann::json::parse(ok->body);
  EXPECT_EQ(layout["axes"], kAxes);
  EXPECT_EQ(layout["mode_names"][2], "b1");
  httplib::Headers bearer{{"Authorization", "Bearer tok"}};
  EXPECT_EQ(c.Get("/layout", bearer)->status, 200);
  EXPECT_EQ(c.Get("/")->status, 200);  // the page itself holds no data
  EXPECT_EQ(c.Get("/chart.js")->status, 200);
}

// The live analyzer learns the phase labels from the master's telemetry after the page may
// have loaded: the layout and the download follow them.
TEST_F(DashboardServer, PhaseLabelsSetLaterReachTheLayoutAndTheDownload) {
  hapnet::dashboard::DashboardOptions o;
  o.port = 0;
  hapnet::dashboard::Layout layout;
  layout.angles_deg = {-100, 25, 70, 110, 150};
  layout.mode_names = {"a0", "a1", "b1", "a2", "b2"};
  Dashboard dash(o, layout);
  const std::string url = dash.url();
  httplib::Client c("127.0.0.1", std::stoi(url.substr(url.rfind(':') + 1)));
  auto phase_column = [&] {
    const std::string csv = c.Get("/history.csv")->body;
    const std::size_t head = csv.find("\nt,");
    return csv.substr(head + 1, csv.find('\n', head + 1) - head - 1).find(",phase,") !=
           std::string::npos;
  };
  EXPECT_TRUE(nlohmann::json::parse(c.Get("/layout")->body)["phases"].empty());
  EXPECT_FALSE(phase_column());
  dash.SetPhaseLabels({"free", "grasp"});
  EXPECT_EQ(nlohmann::json::parse(c.Get("/layout")->body)["phases"],
            nlohmann::json({"free", "grasp"}));
  EXPECT_TRUE(phase_column());
}

TEST_F(DashboardServer, FramesCarryTheNewestPairAndEventsAndTheCsvIsARecording) {
  hapnet::record::RecordingRow row;
  hapnet::analysis::PairModes pm;
  hapnet::dashboard::NodeView master;
  master.coupling_state = 2;
  dash_->FeedNode(0, master);
  for (int k = 0; k < 10000; ++k) {  // 10 s at 1 kHz over 3 blocks; the history keeps 2 s
    row.t_s = k * 1e-3;
    row.master_position_m = hapnet::AxisVector::Constant(kAxes, 0.01 + 1e-6 * k);
    row.slave_position_m = row.master_position_m;
    row.master_force_N = hapnet::AxisVector::LinSpaced(kAxes, 0.1, 0.5);
    row.slave_force_N = -row.master_force_N;
    Analyze(row, pm);
    const double extras[hapnet::record::kPairExtraColumns] = {
        static_cast<double>(k + 1), static_cast<double>(k + 1), 0.0, 1.0, 1.0};
    dash_->FeedPair(row, k < 8500 ? "free" : "grasp", pm, extras);
  }
  dash_->FlushPending();  // as the analyzer does once per wakeup
  master.coupling_state = 3;
  master.reason = 2;  // peer timeout
  dash_->FeedNode(0, master);
  auto c = Client();
  auto fr = c.Get("/frame?token=tok");
  ASSERT_EQ(fr->status, 200);
  const auto f = nlohmann::json::parse(fr->body);
  EXPECT_GT(dash_->frames(), 0u);
  EXPECT_EQ(f["phase"], "grasp");
  EXPECT_NEAR(f["slave"]["thd_f"].get<double>(), pm.slave.thd_force, 1e-12);
  ASSERT_GE(f["events"].size(), 2u);
  EXPECT_EQ(f["events"].back()["state"], "safe");
  EXPECT_EQ(f["events"].back()["reason"], "peer timeout");
  EXPECT_EQ(f["nodes"][0]["state"], "safe");

  auto all = c.Get("/history.csv?token=tok");  // history_s = 2: 7.999 .. 9.999 s
  ASSERT_EQ(all->status, 200);
  EXPECT_NE(all->body.find("\n7.999,"), std::string::npos);
  EXPECT_EQ(all->body.find("\n7.998,"), std::string::npos);
  auto csv = c.Get("/history.csv?token=tok&seconds=1");
  ASSERT_EQ(csv->status, 200);
  std::istringstream in(csv->body);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "# angles_deg: -100,25,70,110,150");
  std::getline(in, line);
  EXPECT_EQ(line.rfind("t,m_x1,m_x2", 0), 0u) << line;
  EXPECT_NE(line.find(",phase,m_seq,s_seq,pair_skew_s,m_sent,s_sent"), std::string::npos) << line;
  int rows = 0;
  std::string last;
  while (std::getline(in, line)) {
    ++rows;
    last = line;
  }
  EXPECT_NEAR(rows, 1001, 2);  // the last second
  EXPECT_EQ(last.rfind("9.999,", 0), 0u) << last;
  EXPECT_NE(last.find(",grasp,10000,10000,0"), std::string::npos) << last;
}

// The frame's per-mode tracking: RMS of X_m - X_s and F_m + F_s per mode since the current
// phase began, against the modes computed here (an a1 error of 2 um, an a0 force sum of 0.3 N).
TEST_F(DashboardServer, FramesCarryThePerModeTrackingOfThePhase) {
  const hapnet::modal::DfsTransform dfs =
      hapnet::modal::DfsTransform::FromDegrees(std::vector<double>{-100, 25, 70, 110, 150});
  hapnet::AxisVector a1 = hapnet::AxisVector::Zero(kAxes), a0 = a1;
  a1(1) = 2e-6;  // modes
  a0(0) = 0.3;
  hapnet::record::RecordingRow row;
  hapnet::analysis::PairModes pm;
  for (int k = 0; k < 300; ++k) {
    row.t_s = k * 1e-3;
    row.slave_position_m = hapnet::AxisVector::Constant(kAxes, 0.01);
    // Before the grasp a large error that must not count once the grasp begins.
    row.master_position_m =
        row.slave_position_m + dfs.inverse_matrix() * (k < 100 ? (1e3 * a1).eval() : a1);
    row.slave_force_N = hapnet::AxisVector::LinSpaced(kAxes, 0.5, 1.0);
    row.master_force_N = -row.slave_force_N + dfs.inverse_matrix() * a0;
    Analyze(row, pm);
    const double extras[hapnet::record::kPairExtraColumns] = {
        static_cast<double>(k + 1), static_cast<double>(k + 1), 0.0, 1.0, 1.0};
    dash_->FeedPair(row, k < 100 ? "free" : "grasp", pm, extras);
  }
  hapnet::dashboard::NodeView master;
  master.coupling_state = 2;
  dash_->FeedNode(0, master);  // an event: a frame of the newest pair at once
  auto c = Client();
  const auto f = nlohmann::json::parse(c.Get("/frame?token=tok")->body);
  const auto& t = f["tracking"];
  EXPECT_EQ(t["phase"], "grasp");
  EXPECT_EQ(t["rows"], 200);
  ASSERT_EQ(t["rms_x_m"].size(), static_cast<std::size_t>(kAxes));
  EXPECT_NEAR(t["rms_x_m"][1].get<double>(), 2e-6, 1e-12);
  EXPECT_NEAR(t["rms_x_m"][0].get<double>(), 0.0, 1e-12);
  EXPECT_NEAR(t["rms_f_N"][0].get<double>(), 0.3, 1e-9);
  EXPECT_NEAR(t["rms_f_N"][2].get<double>(), 0.0, 1e-9);
}

// A browser that stops reading (a stalled tab, a slow link) costs frames, never data: with an
// /events stream that is never read and CSV downloads running all the while, feeding pairs goes
// on at the speed it has without clients, and the history keeps every row.
TEST_F(DashboardServer, AStalledBrowserCostsFramesNotData) {
  hapnet::record::RecordingRow row;
  hapnet::analysis::PairModes pm;
  row.master_position_m = hapnet::AxisVector::Constant(kAxes, 0.01);
  row.slave_position_m = row.master_position_m;
  row.master_force_N = hapnet::AxisVector::LinSpaced(kAxes, 0.1, 0.5);
  row.slave_force_N = -row.master_force_N;
  Analyze(row, pm);
  long k = 0;
  // Feeds n pairs at 1 kHz sample time, in real time when paced; returns the time spent in
  // FeedPair and its longest call [s].
  auto feed = [&](int n, bool paced) {
    double busy_s = 0.0, longest_s = 0.0;
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i, ++k) {
      if (paced) std::this_thread::sleep_until(start + std::chrono::milliseconds(i));
      row.t_s = static_cast<double>(k) * 1e-3;
      const double extras[hapnet::record::kPairExtraColumns] = {
          static_cast<double>(k + 1), static_cast<double>(k + 1), 0.0, 1.0, 1.0};
      const auto t0 = std::chrono::steady_clock::now();
      dash_->FeedPair(row, "grasp", pm, extras);
      const double call_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      busy_s += call_s;
      longest_s = std::max(longest_s, call_s);
    }
    return std::pair{busy_s, longest_s};
  };
  const auto [alone_s, alone_longest_s] = feed(3000, true);

  // The stalled browser: a stream opened with a tiny receive buffer and never read.
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  int small = 1024;
  setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port_));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  const std::string get = "GET /events?token=tok HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  ASSERT_EQ(write(fd, get.data(), get.size()), static_cast<ssize_t>(get.size()));
  std::atomic<bool> done{false};
  std::atomic<int> downloads{0};
  std::thread downloader([&] {
    auto c = Client();
    while (!done) {
      if (auto r = c.Get("/history.csv?token=tok"); r && r->status == 200) ++downloads;
    }
  });
  const std::uint64_t frames_before = dash_->frames();
  const auto [stalled_s, stalled_longest_s] = feed(3000, true);
  done = true;
  downloader.join();
  // The last pairs may have found the history held by a download; the analyzer's loop hands
  // them over next.
  dash_->FlushPending();
  int queued = 0;
  ioctl(fd, FIONREAD, &queued);
  std::printf(
      "3 s of pairs at 1 kHz: %.2f ms in FeedPair alone, %.2f ms with a stalled stream "
      "(%d bytes unread at the browser) and %d downloads beside it; longest call %.2f / "
      "%.2f ms; frames %llu\n",
      alone_s * 1e3, stalled_s * 1e3, queued, downloads.load(), alone_longest_s * 1e3,
      stalled_longest_s * 1e3, static_cast<unsigned long long>(dash_->frames() - frames_before));
  EXPECT_GT(downloads.load(), 0);
  EXPECT_GT(dash_->frames(), frames_before) << "frames go on being built for other browsers";
  EXPECT_GT(queued, 0) << "the stream did send to the stalled browser";
  // No slower than 3 times alone (the downloads share the 2 cores), and no call waits for the
  // stalled socket: a blocking write would stop the feed here for good.
  EXPECT_LT(stalled_s, 3.0 * alone_s + 0.05);
  EXPECT_LT(stalled_longest_s, 0.5);

  // Every row of the last 2 s (history_s) is there, in order, none missing.
  auto csv = Client().Get("/history.csv?token=tok");
  ASSERT_EQ(csv->status, 200);
  std::istringstream in(csv->body);
  std::string line;
  long rows = 0, last_seq = 0, gaps = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 't') continue;
    // m_seq is the column after the phase label.
    const auto at = line.find(",grasp,");
    ASSERT_NE(at, std::string::npos) << line;
    const long seq = std::stol(line.substr(at + 7));
    if (rows > 0 && seq != last_seq + 1) ++gaps;
    last_seq = seq;
    ++rows;
  }
  close(fd);
  EXPECT_EQ(gaps, 0);
  EXPECT_EQ(last_seq, k);
  EXPECT_NEAR(static_cast<double>(rows), 2001.0, 2.0);  // history_s = 2 at 1 kHz
}

}  // namespace

namespace {

// Any N up to 16: the layout names every mode, and frames carry N values per vector.
TEST(DashboardLayout, SixteenActuatorsGiveSixteenModes) {
  std::vector<double> angles;
  for (int k = 0; k < 16; ++k) angles.push_back(-170.0 + 22.5 * k);
  const auto dfs = hapnet::modal::DfsTransform::FromDegrees(angles);
  DashboardOptions o;
  o.port = 0;
  hapnet::dashboard::Layout layout;
  layout.angles_deg = angles;
  layout.mode_names = dfs.mode_names();
  Dashboard dash(o, layout);
  hapnet::modal::ModalAnalyzer an(dfs);
  hapnet::record::RecordingRow row;
  row.master_position_m = hapnet::AxisVector::LinSpaced(16, 0.001, 0.016);
  row.slave_position_m = row.master_position_m;
  row.master_force_N = hapnet::AxisVector::Constant(16, 0.5);
  row.slave_force_N = -row.master_force_N;
  hapnet::analysis::PairModes pm;
  an.Analyze(row.master_position_m, row.master_force_N, pm.master);
  an.Analyze(row.slave_position_m, row.slave_force_N, pm.slave);
  const double extras[hapnet::record::kPairExtraColumns] = {1, 1, 0, 1, 1};
  dash.FeedPair(row, "", pm, extras);
  const std::string url = dash.url();
  httplib::Client c("127.0.0.1", std::stoi(url.substr(url.rfind(':') + 1)));
  const auto layout_json = nlohmann::json::parse(c.Get("/layout")->body);
  EXPECT_EQ(layout_json["axes"], 16);
  ASSERT_EQ(layout_json["mode_names"].size(), 16u);
  EXPECT_EQ(layout_json["mode_names"][15], "a8");
  const auto f = nlohmann::json::parse(c.Get("/frame")->body);
  EXPECT_EQ(f["sx"].size(), 16u);
  EXPECT_EQ(f["slave"]["content_f"].size(), 16u);
}

}  // namespace
