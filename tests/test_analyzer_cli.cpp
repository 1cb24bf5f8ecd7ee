// hapnet-analyzer and hapnet-sim as a user runs them: outputs, and error paths with a clear
// message and a non-zero exit.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "temp_dir.hpp"

namespace {

struct RunResult {
  int exit_code;
  std::string output;  // stdout and stderr
};

RunResult RunCommand(const std::string& command) {
  RunResult r{-1, ""};
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), p)) r.output += buf.data();
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

const std::string kAnalyzer = HAPNET_ANALYZER;
const std::string kHeader = "t,m_x1,m_x2,s_x1,s_x2,m_f1,m_f2,s_f1,s_f2\n";

void ExpectError(const std::string& args, std::initializer_list<std::string> parts) {
  const RunResult r = RunCommand(kAnalyzer + " offline " + args);
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.exit_code, -1) << "crashed: " << r.output;
  for (const auto& p : parts)
    EXPECT_NE(r.output.find(p), std::string::npos) << r.output << "\nmissing " << p;
}

}  // namespace

TEST(AnalyzerCli, SimThenOfflineWithSummary) {
  hapnet::test::TempDir dir;
  const std::string rec = dir.Path("rec.csv"), modes = dir.Path("modes.csv");
  RunResult sim = RunCommand(std::string(HAPNET_SIM) + " -q -s " + HAPNET_SCENARIO_DIR +
                             "/paper.yaml --duration 4 --record-rate 500 -o " + rec);
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  EXPECT_NE(sim.output.find("real-time factor"), std::string::npos);
  RunResult a = RunCommand(kAnalyzer + " offline -i " + rec + " -o " + modes + " --summary");
  ASSERT_EQ(a.exit_code, 0) << a.output;
  EXPECT_NE(a.output.find("| 1 | free | 0.00-3.00"), std::string::npos) << a.output;
  EXPECT_NE(a.output.find("| 2 | grasp |"), std::string::npos) << a.output;
  EXPECT_TRUE(std::filesystem::exists(dir.Path("modes.summary.md")));
  std::ifstream in(modes);
  std::string line;
  int rows = -1;
  while (std::getline(in, line)) ++rows;
  EXPECT_EQ(rows, 2000);
}

TEST(AnalyzerCli, UnreadableInput) {
  ExpectError("-i /nonexistent/rec.csv -o /tmp/x.csv",
              {"error", "/nonexistent/rec.csv", "cannot open"});
}

TEST(AnalyzerCli, EmptyFile) {
  hapnet::test::TempDir dir;
  ExpectError("-i " + dir.Write("e.csv", "") + " -o " + dir.Path("m.csv"), {"e.csv:1", "empty"});
}

TEST(AnalyzerCli, MissingColumn) {
  hapnet::test::TempDir dir;
  const std::string f = dir.Write("r.csv", "t,m_x1,s_x1,m_f1\n0,1,1,1\n");
  ExpectError("-i " + f + " --angles-deg 0 -o " + dir.Path("m.csv"),
              {"r.csv:1", "missing column 's_f1'"});
}

TEST(AnalyzerCli, NonNumericCell) {
  hapnet::test::TempDir dir;
  const std::string f = dir.Write("r.csv", kHeader + "0,1,1,1,1,1,1,1,1\n0.1,1,1,1,1,1,x1,1,1\n");
  ExpectError("-i " + f + " --angles-deg 0,180 -o " + dir.Path("m.csv"),
              {"r.csv:3:7 (column 'm_f2')", "not a number: 'x1'"});
}

TEST(AnalyzerCli, AnglesNotMatchingN) {
  hapnet::test::TempDir dir;
  const std::string f = dir.Write("r.csv", kHeader + "0,1,1,1,1,1,1,1,1\n");
  ExpectError("-i " + f + " --angles-deg 0,90,180 -o " + dir.Path("m.csv"),
              {"N = 2 actuators", "3 angles were given with --angles-deg"});
  ExpectError("-i " + f + " -o " + dir.Path("m.csv"), {"no actuator angles", "--angles-deg"});
  ExpectError("-i " + f + " --angles-deg 0,abc -o " + dir.Path("m.csv"), {"angle 2", "abc"});
}

TEST(AnalyzerCli, SingularAngles) {
  hapnet::test::TempDir dir;
  const std::string f = dir.Write("r.csv", kHeader + "0,1,1,1,1,1,1,1,1\n");
  ExpectError("-i " + f + " --angles-deg 10,370 -o " + dir.Path("m.csv"),
              {"actuators 1 and 2 are at the same angle"});
}

TEST(AnalyzerCli, HeaderWithoutRows) {
  hapnet::test::TempDir dir;
  const std::string f = dir.Write("r.csv", "# angles_deg: 0,180\n" + kHeader);
  ExpectError("-i " + f + " -o " + dir.Path("m.csv"), {"r.csv:3", "no data rows"});
}

TEST(AnalyzerCli, UnwritableOutput) {
  hapnet::test::TempDir dir;
  const std::string f =
      dir.Write("r.csv", "# angles_deg: 0,180\n" + kHeader + "0,1,1,1,1,1,1,1,1\n");
  ExpectError("-i " + f + " -o /nonexistent/dir/m.csv",
              {"/nonexistent/dir/m.csv", "cannot create"});
}

// A usage error is a clean exit with CLI11's non-zero code and a message, never a crash (the
// -1 of RunCommand) or a silent success.
TEST(AnalyzerCli, UsageErrors) {
  const RunResult r = RunCommand(kAnalyzer);
  EXPECT_GT(r.exit_code, 0) << r.output;
  EXPECT_LT(r.exit_code, 128) << r.output;
  EXPECT_NE(r.output.find("A subcommand is required"), std::string::npos) << r.output;
  const RunResult s = RunCommand(std::string(HAPNET_SIM) + " -s /nonexistent.yaml -o /tmp/x.csv");
  EXPECT_GT(s.exit_code, 0) << s.output;
  EXPECT_LT(s.exit_code, 128) << s.output;
  EXPECT_NE(s.output.find("File does not exist: /nonexistent.yaml"), std::string::npos) << s.output;
}

TEST(SimCli, BadScenarioIsRefusedNamingFileAndKey) {
  hapnet::test::TempDir dir;
  const std::string f = dir.Write("s.yaml",
                                  "angles_deg: [0, 120, 240]\nrate_hz: 0\n"
                                  "phases: [{label: free, duration_s: 1}]\n");
  const RunResult r = RunCommand(std::string(HAPNET_SIM) + " -s " + f + " -o " + dir.Path("r.csv"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("s.yaml:2:10: key 'rate_hz': value 0 is out of range"), std::string::npos)
      << r.output;
}

TEST(NodeCli, BadConfigsAreRefusedBeforeAnythingMoves) {
  hapnet::test::TempDir dir;
  const std::string scen = std::string(HAPNET_SCENARIO_DIR) + "/paper.yaml";
  const std::string bad_rate =
      dir.Write("m.yaml", "drive: {scenario: " + scen + "}\nrate_hz: fast\n");
  RunResult r = RunCommand(std::string(HAPNET_MASTER) + " -c " + bad_rate);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("m.yaml:2:10: key 'rate_hz': expected a number, got 'fast'"),
            std::string::npos)
      << r.output;
  const std::string wrong_side =
      dir.Write("s.yaml", "side: master\ndrive: {scenario: " + scen + "}\n");
  r = RunCommand(std::string(HAPNET_SLAVE) + " -c " + wrong_side);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("this config is for the master, not the slave"), std::string::npos)
      << r.output;
  r = RunCommand(std::string(HAPNET_SLAVE) + " -c /nonexistent/slave.yaml");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("/nonexistent/slave.yaml: cannot open"), std::string::npos) << r.output;
  const std::string typo =
      dir.Write("t.yaml", "drive: {scenario: " + scen + "}\nwatchdog: {timeout: 1}\n");
  r = RunCommand(std::string(HAPNET_MASTER) + " -c " + typo);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("unknown key 'watchdog.timeout'"), std::string::npos) << r.output;
}

TEST(AnalyzerCli, LiveConfigErrors) {
  hapnet::test::TempDir dir;
  const std::string f = dir.Write("a.yaml", "angles_deg: [0, 0]\n");
  RunResult r = RunCommand(kAnalyzer + " live -c " + f);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("a.yaml:1:13: key 'angles_deg'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("same angle"), std::string::npos) << r.output;
  const std::string g = dir.Write("b.yaml", "dds: {domain: 7}\n");
  r = RunCommand(kAnalyzer + " live -c " + g);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("give 'angles_deg' or a 'scenario'"), std::string::npos) << r.output;
}

// The outputs open with the master's first batch (its phase labels decide the columns): an
// unwritable path is refused at start-up all the same, and a run that saw no master leaves
// the header, without a phase column.
TEST(AnalyzerCli, LiveOutputsAreCheckedAtStartAndOpenWithTheMaster) {
  hapnet::test::TempDir dir;
  const std::string dds = std::string(HAPNET_SCENARIO_DIR) + "/../dds/cyclonedds-loopback.xml";
  const std::string f = dir.Write("a.yaml",
                                  "angles_deg: [-100, 25, 70, 110, 150]\ndds: {domain: 211, "
                                  "topic_prefix: clitest_nomaster_, config_file: " +
                                      dds + "}\n");
  RunResult r = RunCommand(kAnalyzer + " live -q -c " + f +
                           " --recording /nonexistent/dir/r.csv --duration 0.3");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("/nonexistent/dir/r.csv: cannot create"), std::string::npos) << r.output;
  const std::string rec = dir.Path("r.csv");
  r = RunCommand(kAnalyzer + " live -q -c " + f + " --recording " + rec + " --duration 0.3");
  EXPECT_EQ(r.exit_code, 3) << r.output;  // no rows
  std::ifstream in(rec);
  std::string line, header;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] != '#') {
      header = line;
      break;
    }
  }
  EXPECT_EQ(header.rfind("t,m_x1,", 0), 0u) << header;
  EXPECT_EQ(header.find(",phase"), std::string::npos) << header;
}
