// The recording CSV: round trip, metadata, and errors that name file, line and column.
#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <thread>

#include "hapnet/analysis/offline.hpp"
#include "hapnet/record/recording_csv.hpp"
#include "temp_dir.hpp"

using namespace hapnet;
using record::RecordingError;
using record::RecordingReader;

namespace {

const std::string kHeader = "t,m_x1,m_x2,s_x1,s_x2,m_f1,m_f2,s_f1,s_f2,phase\n";

void ExpectReadError(const std::string& text, std::initializer_list<std::string> parts) {
  test::TempDir dir;
  const std::string file = dir.Write("rec.csv", text);
  try {
    RecordingReader r(file);
    record::RecordingRow row;
    while (r.Next(row)) {
    }
    ADD_FAILURE() << "accepted:\n" << text;
  } catch (const RecordingError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(file), std::string::npos) << what;
    for (const auto& p : parts)
      EXPECT_NE(what.find(p), std::string::npos) << what << "\nmissing " << p;
  }
}

}  // namespace

TEST(Recording, WriteThenReadRoundTrips) {
  test::TempDir dir;
  const std::string file = dir.Path("rec.csv");
  {
    record::RecordingWriter w(file, {{"angles_deg", "0,180"}, {"rate_hz", "1000"}}, 2, true,
                              {"extra"});
    record::RecordingRow row;
    row.master_position_m.resize(2);
    row.slave_position_m.resize(2);
    row.master_force_N.resize(2);
    row.slave_force_N.resize(2);
    for (int k = 0; k < 3; ++k) {
      row.t_s = 0.001 * k;
      row.master_position_m << 0.01 + k * 1e-6, -0.002;
      row.slave_position_m << 0.0099, 0.0;
      row.master_force_N << -1.25, 0.5;
      row.slave_force_N << 1.2, -0.5;
      const double extra = 42.0;
      w.Write(row, k < 2 ? "free" : "grasp", &extra);
    }
    w.Close();
  }
  RecordingReader r(file);
  EXPECT_EQ(r.axes(), 2);
  EXPECT_EQ(r.Meta("angles_deg").value(), "0,180");
  EXPECT_EQ(r.Meta("rate_hz").value(), "1000");
  record::RecordingRow row;
  int n = 0;
  while (r.Next(row)) {
    EXPECT_NEAR(row.master_position_m(0), 0.01 + n * 1e-6, 1e-12);
    EXPECT_DOUBLE_EQ(row.master_force_N(0), -1.25);
    EXPECT_EQ(r.phase_labels()[row.phase], n < 2 ? "free" : "grasp");
    ++n;
  }
  EXPECT_EQ(n, 3);
}

// A row written after a flush stays in the process until the next flush falls due; FlushIfDue()
// hands it to the kernel once kFlushIntervalS has passed, with no further row written.
TEST(Recording, FlushIfDueHandsAQuietWritersRowsToTheKernelAfterTheInterval) {
  test::TempDir dir;
  const std::string file = dir.Path("rec.csv");
  auto rows_on_disk = [&] {
    std::ifstream in(file);
    std::string line;
    int rows = 0;
    while (std::getline(in, line)) rows += !line.empty() && line[0] != '#' && line[0] != 't';
    return rows;
  };
  record::RecordingWriter w(file, {{"angles_deg", "0"}}, 1, false);
  record::RecordingRow row;
  for (auto* v :
       {&row.master_position_m, &row.slave_position_m, &row.master_force_N, &row.slave_force_N}) {
    v->setZero(1);
  }
  w.Flush();
  w.Write(row, "");
  w.FlushIfDue();
  EXPECT_EQ(rows_on_disk(), 0) << "flushed before the interval";
  std::this_thread::sleep_for(
      std::chrono::duration<double>(record::RecordingWriter::kFlushIntervalS + 0.05));
  EXPECT_EQ(rows_on_disk(), 0) << "a row reached the disk without a flush";
  w.FlushIfDue();
  EXPECT_EQ(rows_on_disk(), 1);
}

TEST(Recording, ColumnsMayComeInAnyOrder) {
  test::TempDir dir;
  const std::string file =
      dir.Write("rec.csv", "s_f1,s_x1,m_f1,t,m_x1,note\n0.5,0.2,-0.5,0.0,0.21,x\n");
  RecordingReader r(file);
  record::RecordingRow row;
  ASSERT_TRUE(r.Next(row));
  EXPECT_DOUBLE_EQ(row.master_position_m(0), 0.21);
  EXPECT_DOUBLE_EQ(row.slave_force_N(0), 0.5);
  EXPECT_FALSE(r.has_phase());
}

// The reader takes the file in 1 MiB blocks: a line longer than a block, rows across block
// boundaries, CRLF line ends and a last row without a newline all read as written.
TEST(Recording, ReadsLongLinesBlockBoundariesCrlfAndAMissingLastNewline) {
  test::TempDir dir;
  std::string text = "# note: " + std::string(3u << 20, 'x') + "\r\n" + kHeader;
  const int rows = 60000;  // about 2.4 MB of rows
  for (int k = 0; k < rows; ++k) {
    text += std::to_string(k * 1e-3) + ",0.001,0.002,0.003,0.004,1.5,2.5,-1.5,-2.5,grasp";
    if (k + 1 < rows) text += k % 2 ? "\r\n" : "\n";
  }
  const std::string file = dir.Write("rec.csv", text);
  RecordingReader r(file);
  ASSERT_EQ(r.metadata().size(), 1u);
  EXPECT_EQ(r.metadata()[0].second.size(), 3u << 20);
  record::RecordingRow row;
  int n = 0;
  double last_t = -1.0;
  while (r.Next(row)) {
    EXPECT_DOUBLE_EQ(row.slave_force_N(1), -2.5) << n;
    last_t = row.t_s;
    ++n;
  }
  EXPECT_EQ(n, rows);
  EXPECT_DOUBLE_EQ(last_t, (rows - 1) * 1e-3);
  EXPECT_EQ(r.phase_labels(), std::vector<std::string>{"grasp"});
}

TEST(Recording, RefusesAMissingColumn) {
  ExpectReadError("t,m_x1,m_x2,s_x1,m_f1,m_f2,s_f1,s_f2\n0,1,1,1,1,1,1,1\n",
                  {":1", "missing column 's_x2'"});
  ExpectReadError("m_x1,s_x1,m_f1,s_f1\n0,0,0,0\n", {"missing column 't'"});
  ExpectReadError("t,a,b\n0,1,2\n", {"missing column 'm_x1'"});
}

TEST(Recording, RefusesANonNumericCellNamingLineAndColumn) {
  ExpectReadError("# angles_deg: 0,180\n" + kHeader + "0,1,1,1,1,1,1,1,1,free\n" +
                      "0.1,1,1,1,abc,1,1,1,1,free\n",
                  {":4:5 (column 's_x2')", "not a number: 'abc'"});
  ExpectReadError(kHeader + "0,1,1,1,1,1,1,inf,1,free\n", {":2:8 (column 's_f1')", "finite"});
}

TEST(Recording, RefusesShortRowsEmptyFilesAndUnreadablePaths) {
  ExpectReadError(kHeader + "0,1,1,1\n", {":2", "row has 4 cells, the header has 10"});
  ExpectReadError("", {"empty"});
  ExpectReadError("# only: metadata\n", {"empty"});
  EXPECT_THROW(RecordingReader("/nonexistent/rec.csv"), RecordingError);
}

TEST(Recording, RefusesTimeGoingBackwards) {
  ExpectReadError(kHeader + "0.2,1,1,1,1,1,1,1,1,free\n0.1,1,1,1,1,1,1,1,1,free\n",
                  {":3:1 (column 't')", "time goes backwards"});
}

TEST(Offline, RefusesAnglesThatDoNotMatchN) {
  test::TempDir dir;
  analysis::OfflineOptions o;
  o.input =
      dir.Write("rec.csv", "# angles_deg: 0,120,240\n" + kHeader + "0,1,1,1,1,1,1,1,1,free\n");
  o.output = dir.Path("modes.csv");
  try {
    analysis::RunOffline(o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("N = 2 actuators (m_x1..m_x2) but 3 angles"),
              std::string::npos)
        << e.what();
  }
}

TEST(Offline, WritesEveryModeColumnAndNanWhereUndefined) {
  test::TempDir dir;
  analysis::OfflineOptions o;
  // Two actuators at 0 and pi: a0 = mean, a1 = half difference; forces 0: indices undefined.
  o.input = dir.Write(
      "rec.csv", "# angles_deg: 0,180\n" + kHeader + "0,0.012,0.008,0.012,0.008,0,0,0,0,free\n");
  o.output = dir.Path("modes.csv");
  const auto result = analysis::RunOffline(o);
  EXPECT_EQ(result.rows, 1);
  std::ifstream in(o.output);
  std::string header, line;
  std::getline(in, header);
  std::getline(in, line);
  EXPECT_EQ(header,
            "t,phase,m_X_a0,m_X_a1,m_F_a0,m_F_a1,m_thd_x,m_thd_f,m_cr_x_a0,m_cr_x_a1,m_cr_f_a0,"
            "m_cr_f_a1,s_X_a0,s_X_a1,s_F_a0,s_F_a1,s_thd_x,s_thd_f,s_cr_x_a0,s_cr_x_a1,"
            "s_cr_f_a0,s_cr_f_a1");
  EXPECT_EQ(line,
            "0,free,0.01,0.002,0,0,0,nan,0.8333333333,0.1666666667,nan,nan,"
            "0.01,0.002,0,0,0,nan,0.8333333333,0.1666666667,nan,nan");
}

namespace {

std::string ToChars(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::general, 10);
  return std::string(buf, r.ptr);
}

std::string Fast(double v) {
  char buf[64];
  return std::string(buf, hapnet::record::FormatG10(buf, v));
}

}  // namespace

// The fast formatter must write exactly what std::to_chars(general, 10) writes, for every
// value: random magnitudes over the whole double range, recording-like values, powers of ten
// and their neighbours, rounding ties at the tenth digit and the carries that change the
// exponent (9999999999.5 -> 1e+10).
TEST(FormatG10, WritesExactlyWhatToCharsWrites) {
  std::mt19937_64 gen(20261218);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_int_distribution<int> exp10(-20, 20);
  std::uniform_int_distribution<std::uint64_t> bits;
  long checked = 0;
  auto expect = [&](double v) {
    std::uint64_t b;
    std::memcpy(&b, &v, sizeof b);
    ASSERT_EQ(Fast(v), ToChars(v)) << "value bits " << std::hex << b;
    ++checked;
  };
  for (int i = 0; i < 3000000; ++i) expect(unit(gen) * std::pow(10.0, exp10(gen)));
  for (int i = 0; i < 300000; ++i) {  // arbitrary bit patterns (nan and inf included)
    const std::uint64_t b = bits(gen);
    double v;
    std::memcpy(&v, &b, sizeof v);
    if (!std::isnan(v)) expect(v);
  }
  for (int p = -8; p <= 16; ++p) {
    const double t = std::pow(10.0, p);
    for (double v : {t, std::nextafter(t, 0.0), std::nextafter(t, 1e300)}) {
      expect(v);
      expect(-v);
    }
  }
  for (int i = 0; i < 200000; ++i) {  // ties: ten digits and a half, at every scale
    const double m = 1e9 + static_cast<double>(bits(gen) % 9000000000ULL) + 0.5;
    const double v = m * std::pow(10.0, exp10(gen) % 6 - 9);
    expect(v);
    expect(std::nextafter(v, 0.0));
    expect(std::nextafter(v, 1e300));
  }
  // Whole numbers take a path of their own below 10^10 (sequences, flags, zero).
  for (int i = 0; i < 200000; ++i) {
    const double v = static_cast<double>(bits(gen) % (i % 2 ? 10000000000ULL : 1000000ULL));
    expect(v);
    expect(-v);
  }
  for (double v : {1.0, 9999999999.0, 10000000000.0, 10000000001.0, 1e12, 4503599627370496.0}) {
    expect(v);
    expect(-v);
  }
  for (double v : {0.0, -0.0, 9999999999.5, 9999999999.4, 99999.999995, 0.000099999999995, 1e-5,
                   1e15, -1e15, 123456789012345.0, 0.1, 0.5, 1.5, 2.5e-5,
                   std::numeric_limits<double>::infinity(), std::numeric_limits<double>::min(),
                   std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::max()}) {
    expect(v);
    expect(-v);
  }
  EXPECT_GT(checked, 3000000);
}
