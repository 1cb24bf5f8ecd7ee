#include "hapnet/record/recording_csv.hpp"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <sstream>

namespace hapnet::record {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

}  // namespace

std::string JoinNumbers(const std::vector<double>& values) {
  std::ostringstream s;
  for (std::size_t i = 0; i < values.size(); ++i) s << (i ? "," : "") << values[i];
  return s.str();
}

void SplitCsv(std::string_view line, std::vector<std::string_view>& cells) {
  cells.clear();
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      cells.push_back(Trim(line.substr(start)));
      return;
    }
    cells.push_back(Trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

namespace {

constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                             1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
// 10^e for e = -13 .. 15 as the nearest doubles, to find the decimal exponent.
constexpr int kMinDecade = -13;
constexpr double kDecade[] = {1e-13, 1e-12, 1e-11, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4,
                              1e-3,  1e-2,  1e-1,  1e0,   1e1,  1e2,  1e3,  1e4,  1e5,  1e6,
                              1e7,   1e8,   1e9,   1e10,  1e11, 1e12, 1e13, 1e14, 1e15};

constexpr char kPairs[] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

// Writes the five decimal digits of x (x < 10^5) to out[0..4].
inline void FiveDigits(char* out, std::uint32_t x) noexcept {
  const std::uint32_t a = x / 1000, r = x % 1000, b = r / 10;
  std::memcpy(out, kPairs + 2 * a, 2);
  std::memcpy(out + 2, kPairs + 2 * b, 2);
  out[4] = static_cast<char>('0' + r % 10);
}

// Writes the ten decimal digits of m (10^9 <= m < 10^10) to out[0..9]: two independent halves.
inline void TenDigits(char* out, std::uint64_t m) noexcept {
  const auto hi = static_cast<std::uint32_t>(m / 100000);
  FiveDigits(out, hi);
  FiveDigits(out + 5, static_cast<std::uint32_t>(m - std::uint64_t{hi} * 100000));
}

}  // namespace

char* FormatG10(char* out, double value) noexcept {
  const double a = std::fabs(value);
  // Whole numbers below 10^10 (sequences, flags, zero) print as integers under %.10g.
  if (a < 1e10 && value == static_cast<double>(static_cast<std::int64_t>(value))) {
    char* const end = out + 32;
    if (value == 0.0 && std::signbit(value)) *out++ = '-';
    return std::to_chars(out, end, static_cast<std::int64_t>(value)).ptr;
  }
  // The fast path covers what recordings hold: finite, nonzero, 1e-13 <= |x| < 1e15 (so that
  // the scale 10^(9-e) is an exact double).
  if (!(a >= 1e-13 && a < 1e15)) {
    return std::to_chars(out, out + 32, value, std::chars_format::general, 10).ptr;
  }
  // log10(2) ~ 1233 / 4096 gives the decimal exponent from the binary one, or one more.
  const int binary_exponent =
      static_cast<int>((std::bit_cast<std::uint64_t>(a) >> 52) & 0x7ff) - 1023;  // a is normal
  int e = (binary_exponent * 1233) >> 12;
  if (e < kMinDecade) e = kMinDecade;
  if (e < 14 && a >= kDecade[e + 1 - kMinDecade]) ++e;
  if (e > kMinDecade && a < kDecade[e - kMinDecade]) --e;
  // a scaled to ten digits in one correctly rounded operation (the powers up to 1e22 are exact).
  const int k = 9 - e;
  const double scaled = k >= 0 ? a * kPow10[k] : a / kPow10[-k];
  if (!(scaled >= 1e9 && scaled < 1e10)) {
    return std::to_chars(out, out + 32, value, std::chars_format::general, 10).ptr;
  }
  auto m = static_cast<std::uint64_t>(scaled);
  const double frac = scaled - static_cast<double>(m);
  // scaled is within 1.2e-6 of a * 10^k; a fraction that close to one half could round either
  // way exactly, so those go to the exact formatter.
  if (std::fabs(frac - 0.5) < 4e-6) {
    return std::to_chars(out, out + 32, value, std::chars_format::general, 10).ptr;
  }
  if (frac > 0.5) ++m;
  if (m == 10000000000ULL) {
    m = 1000000000ULL;
    ++e;
  }
  // Copies are of fixed sizes (no memcpy calls); out has room for what lies past the end.
  char digits[32];
  TenDigits(digits, m);
  std::memset(digits + 10, '0', 16);
  int last = 9;  // %g drops trailing zeros
  while (last > 0 && digits[last] == '0') --last;
  char* p = out;
  if (value < 0) *p++ = '-';
  if (e < -4 || e >= 10) {
    p[0] = digits[0];
    p[1] = '.';
    std::memcpy(p + 2, digits + 1, 9);
    p += last > 0 ? last + 2 : 1;
    p[0] = 'e';
    p[1] = e < 0 ? '-' : '+';
    const int x = e < 0 ? -e : e;  // |e| <= 14 here
    std::memcpy(p + 2, kPairs + 2 * x, 2);
    p += 4;
  } else if (e >= 0) {
    // The digits, then from digit e + 1 on again one place further, after the point.
    std::memcpy(p, digits, 16);
    std::memcpy(p + e + 2, digits + e + 1, 16);
    p[e + 1] = '.';
    p += last > e ? last + 2 : e + 1;
  } else {
    // 0.000ddd: at most four zeros after the point (e >= -4 here).
    std::memcpy(p, "0.000000", 8);
    p += 1 - e;
    std::memcpy(p, digits, 16);
    p += last + 1;
  }
  return p;
}

namespace {

// A recording's cell for @p value: FormatG10, or `nan`. @p out has room for 32 bytes.
char* FormatCell(char* out, double value) noexcept {
  if (!std::isnan(value)) return FormatG10(out, value);
  std::memcpy(out, "nan", 3);
  return out + 3;
}

}  // namespace

void AppendNumber(std::string& out, double value) {
  char buf[32];
  out.append(buf, static_cast<std::size_t>(FormatCell(buf, value) - buf));
}

bool RecordingReader::ReadLine(std::string_view& line) {
  for (;;) {
    const char* begin = chunk_.data() + pos_;
    const char* end = chunk_.data() + len_;
    if (const void* nl = std::memchr(begin, '\n', static_cast<std::size_t>(end - begin))) {
      const char* at = static_cast<const char*>(nl);
      line = std::string_view(begin, static_cast<std::size_t>(at - begin));
      pos_ = static_cast<std::size_t>(at - chunk_.data()) + 1;
      return true;
    }
    const auto rest = static_cast<std::size_t>(end - begin);
    if (eof_) {
      if (rest == 0) return false;
      line = std::string_view(begin, rest);  // the last line, without a newline
      pos_ = len_;
      return true;
    }
    // Keep the partial line: to the front, or (a line longer than a block) into a larger block.
    if (rest == chunk_.size()) {
      chunk_.resize(chunk_.size() * 2);
    } else {
      std::memmove(chunk_.data(), begin, rest);
    }
    in_.read(chunk_.data() + rest, static_cast<std::streamsize>(chunk_.size() - rest));
    if (in_.bad()) Fail(-1, "read error");
    len_ = rest + static_cast<std::size_t>(in_.gcount());
    pos_ = 0;
    eof_ = in_.eof();
  }
}

namespace {

// A block of 1 MiB for a long recording; a short file needs no more than its size (a fuzzer's
// input: zeroing 1 MiB per file was most of its time). Not a regular file: 1 MiB.
std::size_t FirstBlockBytes(const std::string& path) {
  constexpr std::size_t kMax = std::size_t{1} << 20;
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec || size >= kMax) return kMax;
  return std::max<std::size_t>(static_cast<std::size_t>(size) + 1, 4096);
}

}  // namespace

RecordingReader::RecordingReader(const std::string& path)
    : path_(path), in_(path, std::ios::binary), chunk_(FirstBlockBytes(path)) {
  if (!in_) throw RecordingError(path + ": cannot open the recording for reading");
  bool have_header = false;
  std::string_view raw;
  while (ReadLine(raw)) {
    ++line_number_;
    std::string_view l = Trim(raw);
    if (l.empty()) continue;
    if (l.front() == '#') {
      l.remove_prefix(1);
      const std::size_t colon = l.find(':');
      if (colon != std::string_view::npos) {
        metadata_.emplace_back(std::string(Trim(l.substr(0, colon))),
                               std::string(Trim(l.substr(colon + 1))));
      }
      continue;
    }
    SplitCsv(l, cells_);
    for (auto c : cells_) columns_.emplace_back(c);
    have_header = true;
    break;
  }
  if (!have_header) {
    throw RecordingError(path + ":" + std::to_string(line_number_ + 1) +
                         ": the recording is empty (no header row)");
  }
  auto find = [&](const std::string& name) {
    for (std::size_t i = 0; i < columns_.size(); ++i) {
      if (columns_[i] == name) return static_cast<int>(i);
    }
    return -1;
  };
  auto require = [&](const std::string& name) {
    const int c = find(name);
    if (c < 0) {
      throw RecordingError(path + ":" + std::to_string(line_number_) + ": missing column '" + name +
                           "' in the header");
    }
    return c;
  };
  t_column_ = require("t");
  phase_column_ = find("phase");
  while (find("m_x" + std::to_string(axes_ + 1)) >= 0) ++axes_;
  if (axes_ == 0) {
    throw RecordingError(path + ":" + std::to_string(line_number_) +
                         ": missing column 'm_x1' in the header (no master positions)");
  }
  if (axes_ > kMaxAxes) {
    throw RecordingError(path + ":" + std::to_string(line_number_) + ": " + std::to_string(axes_) +
                         " axes, more than the supported " + std::to_string(kMaxAxes));
  }
  for (int n = 1; n <= axes_; ++n) {
    const std::string s = std::to_string(n);
    m_x_.push_back(require("m_x" + s));
    s_x_.push_back(require("s_x" + s));
    m_f_.push_back(require("m_f" + s));
    s_f_.push_back(require("s_f" + s));
  }
  if (find("s_x" + std::to_string(axes_ + 1)) >= 0 ||
      find("m_f" + std::to_string(axes_ + 1)) >= 0) {
    throw RecordingError(path + ":" + std::to_string(line_number_) + ": missing column 'm_x" +
                         std::to_string(axes_ + 1) + "' (other columns exist for axis " +
                         std::to_string(axes_ + 1) + ")");
  }
}

std::optional<std::string> RecordingReader::Meta(const std::string& key) const {
  for (const auto& [k, v] : metadata_) {
    if (k == key) return v;
  }
  return std::nullopt;
}

void RecordingReader::Fail(int column, const std::string& message) const {
  std::string where = path_ + ":" + std::to_string(line_number_);
  if (column >= 0) {
    where += ":" + std::to_string(column + 1) + " (column '" + columns_[column] + "')";
  }
  throw RecordingError(where + ": " + message);
}

bool RecordingReader::Next(RecordingRow& row) {
  std::string_view raw;
  while (true) {
    if (!ReadLine(raw)) return false;
    ++line_number_;
    std::string_view l = Trim(raw);
    if (l.empty() || l.front() == '#') continue;
    SplitCsv(l, cells_);
    break;
  }
  if (cells_.size() < columns_.size()) {
    Fail(static_cast<int>(cells_.size()), "row has " + std::to_string(cells_.size()) +
                                              " cells, the header has " +
                                              std::to_string(columns_.size()));
  }
  if (cells_.size() > columns_.size()) {
    Fail(-1, "row has " + std::to_string(cells_.size()) + " cells, the header has " +
                 std::to_string(columns_.size()));
  }
  auto number = [&](int c) {
    const std::string_view s = cells_[c];
    double v = 0.0;
    auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || ec != std::errc() || ptr != s.data() + s.size()) {
      Fail(c, "not a number: '" + std::string(s) + "'");
    }
    if (!std::isfinite(v)) Fail(c, "not a finite number: '" + std::string(s) + "'");
    return v;
  };
  row.t_s = number(t_column_);
  if (row.t_s < last_t_) {
    Fail(t_column_, "time goes backwards (" + std::string(cells_[t_column_]) + " after " +
                        std::to_string(last_t_) + ")");
  }
  last_t_ = row.t_s;
  row.master_position_m.resize(axes_);
  row.slave_position_m.resize(axes_);
  row.master_force_N.resize(axes_);
  row.slave_force_N.resize(axes_);
  for (int n = 0; n < axes_; ++n) {
    row.master_position_m(n) = number(m_x_[n]);
    row.slave_position_m(n) = number(s_x_[n]);
    row.master_force_N(n) = number(m_f_[n]);
    row.slave_force_N(n) = number(s_f_[n]);
  }
  row.phase = -1;
  if (phase_column_ >= 0) {
    const std::string_view label = cells_[phase_column_];
    for (std::size_t i = 0; i < phase_labels_.size(); ++i) {
      if (phase_labels_[i] == label) {
        row.phase = static_cast<int>(i);
        break;
      }
    }
    if (row.phase < 0) {
      phase_labels_.emplace_back(label);
      row.phase = static_cast<int>(phase_labels_.size()) - 1;
    }
  }
  return true;
}

RecordingWriter::RecordingWriter(const std::string& path, const Metadata& metadata, int axes,
                                 bool with_phase, const std::vector<std::string>& extra_columns)
    : path_(path), axes_(axes), with_phase_(with_phase), extras_(extra_columns.size()) {
  // Unbuffered: every flush of buffer_ (whole rows) is one write() to the kernel.
  out_.rdbuf()->pubsetbuf(nullptr, 0);
  out_.open(path);
  if (!out_) throw RecordingError(path + ": cannot create the recording");
  const std::string head = RecordingHeader(metadata, axes, with_phase, extra_columns);
  out_.write(head.data(), static_cast<std::streamsize>(head.size()));
  buffer_.reserve(1 << 16);
  last_flush_ = std::chrono::steady_clock::now();
}

std::string RecordingHeader(const Metadata& metadata, int axes, bool with_phase,
                            const std::vector<std::string>& extra_columns) {
  std::string head;
  for (const auto& [k, v] : metadata) head += "# " + k + ": " + v + '\n';
  head += 't';
  for (const char* q : {"m_x", "s_x", "m_f", "s_f"}) {
    for (int n = 1; n <= axes; ++n) head += std::string(",") + q + std::to_string(n);
  }
  if (with_phase) head += ",phase";
  for (const auto& c : extra_columns) head += ',' + c;
  head += '\n';
  return head;
}

namespace {

// Formats numbers into a block on the stack and appends the block in one piece: an append per
// number cost more than the formatting.
class RowText {
 public:
  explicit RowText(std::string& out) : out_(out) {}
  ~RowText() { Flush(); }
  void Number(double value) {
    if (end_ - p_ < 40) Flush();
    p_ = FormatCell(p_, value);
  }
  void Char(char c) {
    if (p_ == end_) Flush();
    *p_++ = c;
  }
  void Text(std::string_view s) {
    Flush();
    out_ += s;
  }
  void Flush() {
    out_.append(buf_, static_cast<std::size_t>(p_ - buf_));
    p_ = buf_;
  }

 private:
  std::string& out_;
  char buf_[1024];
  char* p_ = buf_;
  char* const end_ = buf_ + sizeof buf_;
};

}  // namespace

void AppendRow(std::string& out, const RecordingRow& row, int axes, const std::string_view* phase,
               const double* extras, std::size_t extra_count) {
  RowText text(out);
  text.Number(row.t_s);
  for (const AxisVector* v :
       {&row.master_position_m, &row.slave_position_m, &row.master_force_N, &row.slave_force_N}) {
    const double* d = v->data();
    for (int n = 0; n < axes; ++n) {
      text.Char(',');
      text.Number(d[n]);
    }
  }
  if (phase != nullptr) {
    text.Char(',');
    text.Text(*phase);
  }
  for (std::size_t i = 0; i < extra_count; ++i) {
    text.Char(',');
    text.Number(extras[i]);
  }
  text.Char('\n');
}

void RecordingWriter::Write(const RecordingRow& row, std::string_view phase, const double* extras) {
  AppendRow(buffer_, row, axes_, with_phase_ ? &phase : nullptr, extras, extras_);
  if (buffer_.size() > (1 << 15)) {
    Flush();
  } else {
    FlushIfDue();
  }
}

void RecordingWriter::FlushIfDue() {
  if (std::chrono::steady_clock::now() - last_flush_ >
      std::chrono::duration<double>(kFlushIntervalS)) {
    Flush();
  }
}

void RecordingWriter::Flush() {
  last_flush_ = std::chrono::steady_clock::now();
  if (!out_.is_open()) return;
  out_.write(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
  buffer_.clear();
  out_.flush();  // one write() per flush, ending at a row boundary
  if (out_.fail()) throw RecordingError(path_ + ": write error (disk full?)");
}

void RecordingWriter::Close() {
  if (!out_.is_open()) return;
  out_.write(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
  buffer_.clear();
  out_.close();
  if (out_.fail()) throw RecordingError(path_ + ": write error (disk full?)");
}

RecordingWriter::~RecordingWriter() {
  try {
    Close();
  } catch (...) {
  }
}

const std::vector<std::string>& PairExtraColumns() {
  static const std::vector<std::string> names{"m_seq", "s_seq", "pair_skew_s", "m_sent", "s_sent"};
  return names;
}

}  // namespace hapnet::record
