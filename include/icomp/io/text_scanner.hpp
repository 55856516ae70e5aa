// A cursor over text mesh and label files (OFF, OBJ, ASCII PLY and STL, label files) that counts
// lines for error messages, accepts a UTF-8 BOM and CRLF line ends, and parses numbers without
// iostreams (the input/output edge, no § of the paper).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "icomp/core/error.hpp"

namespace icomp {
namespace io_detail {

inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }
inline bool is_delimiter(char c) { return is_blank(c) || c == '\n'; }
inline bool is_digit(char c) { return c >= '0' && c <= '9'; }

// Parses a decimal floating-point number at the start of s, ending at a delimiter or the end of s.
// Clinger's fast path (at most 2^53 significand, |power of ten| <= 22) is exact; anything else
// (long mantissas, large exponents, nan, inf, hex) goes through strtod on a bounded copy.
// Returns the number of characters consumed, 0 when s does not start with a number.
inline size_t parse_double(std::string_view s, double& out) {
  static const double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                  1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                  1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  size_t i = 0;
  const size_t n = s.size();
  bool negative = false;
  if (i < n && (s[i] == '+' || s[i] == '-')) negative = s[i++] == '-';
  uint64_t mantissa = 0;
  int significant = 0, exponent = 0, digits = 0;
  bool exact = true;
  auto take_digit = [&](char c, bool fraction) {
    ++digits;
    if (mantissa == 0 && c == '0') {
      if (fraction) --exponent;
      return;
    }
    if (significant < 19) {
      mantissa = mantissa * 10 + static_cast<uint64_t>(c - '0');
      ++significant;
      if (fraction) --exponent;
    } else {
      exact = false;
    }
  };
  while (i < n && is_digit(s[i])) take_digit(s[i++], false);
  if (i < n && s[i] == '.') {
    ++i;
    while (i < n && is_digit(s[i])) take_digit(s[i++], true);
  }
  if (digits > 0 && i < n && (s[i] == 'e' || s[i] == 'E')) {
    size_t j = i + 1;
    bool exp_negative = false;
    if (j < n && (s[j] == '+' || s[j] == '-')) exp_negative = s[j++] == '-';
    if (j < n && is_digit(s[j])) {
      int e = 0;
      while (j < n && is_digit(s[j])) {
        if (e < 100000) e = e * 10 + (s[j] - '0');
        ++j;
      }
      exponent += exp_negative ? -e : e;
      i = j;
    }
  }
  const bool delimited = i == n || is_delimiter(s[i]);
  if (digits > 0 && delimited && exact && mantissa <= (uint64_t(1) << 53) && exponent >= -22 &&
      exponent <= 22) {
    double v = static_cast<double>(mantissa);
    v = exponent < 0 ? v / kPow10[-exponent] : v * kPow10[exponent];
    out = negative ? -v : v;
    return i;
  }
  size_t end = 0;
  while (end < n && !is_delimiter(s[end])) ++end;
  char buffer[512];
  if (end == 0 || end >= sizeof buffer) return 0;
  s.copy(buffer, end);
  buffer[end] = '\0';
  char* stop = nullptr;
  const double v = std::strtod(buffer, &stop);
  if (stop != buffer + end) return 0;
  out = v;
  return end;
}

class TextScanner {
 public:
  TextScanner(std::string_view text, std::string filename)
      : text_(text), filename_(std::move(filename)) {
    if (text_.substr(0, 3) == "\xEF\xBB\xBF") pos_ = 3;
  }

  const std::string& filename() const { return filename_; }
  int line() const { return line_; }
  bool at_end() const { return pos_ >= text_.size(); }
  size_t remaining() const { return text_.size() - pos_; }
  size_t position() const { return pos_; }
  char peek() const { return at_end() ? '\0' : text_[pos_]; }
  void advance() {
    if (!at_end()) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }

  // Skips blanks, line ends and (with hash_comments) '#' comments; false at the end of the text.
  bool skip_to_token(bool hash_comments = true) {
    while (!at_end()) {
      const char c = text_[pos_];
      if (c == '\n') {
        ++line_;
        ++pos_;
      } else if (is_blank(c)) {
        ++pos_;
      } else if (hash_comments && c == '#') {
        skip_line();
      } else {
        return true;
      }
    }
    return false;
  }

  // Skips blanks within the current line; true when a token follows on it.
  bool skip_blanks(bool hash_comments = true) {
    while (!at_end() && is_blank(text_[pos_])) ++pos_;
    return !at_end() && text_[pos_] != '\n' && !(hash_comments && text_[pos_] == '#');
  }

  // Moves past the next line end (or to the end of the text).
  void skip_line() {
    const size_t nl = text_.find('\n', pos_);
    if (nl == std::string_view::npos) {
      pos_ = text_.size();
    } else {
      pos_ = nl + 1;
      ++line_;
    }
  }

  // The run of characters up to the next blank or line end.
  std::string_view token() {
    const size_t start = pos_;
    while (!at_end() && !is_delimiter(text_[pos_])) ++pos_;
    return text_.substr(start, pos_ - start);
  }

  // The rest of the current line without trailing blanks; stops before the line end.
  std::string_view rest_of_line() {
    size_t end = text_.find('\n', pos_);
    if (end == std::string_view::npos) end = text_.size();
    const size_t start = pos_;
    pos_ = end;
    while (end > start && is_blank(text_[end - 1])) --end;
    return text_.substr(start, end - start);
  }

  bool read_double(double& out) {
    const size_t used = parse_double(text_.substr(pos_), out);
    pos_ += used;
    return used > 0;
  }

  // Reads a decimal integer; it may be followed by a delimiter or '/' (OBJ's v/vt/vn).
  bool read_int(int64_t& out) {
    size_t i = pos_;
    const size_t n = text_.size();
    bool negative = false;
    if (i < n && (text_[i] == '+' || text_[i] == '-')) negative = text_[i++] == '-';
    if (i >= n || !is_digit(text_[i])) return false;
    int64_t v = 0;
    while (i < n && is_digit(text_[i])) {
      if (v > (INT64_C(1) << 53)) return false;
      v = v * 10 + (text_[i++] - '0');
    }
    if (i < n && !is_delimiter(text_[i]) && text_[i] != '/') return false;
    out = negative ? -v : v;
    pos_ = i;
    return true;
  }

  // What stands at the cursor, for messages: 'token', "end of line" or "end of file".
  std::string what_is_here() const {
    if (at_end()) return "end of file";
    if (text_[pos_] == '\n' || text_[pos_] == '\r') return "end of line";
    size_t end = pos_;
    while (end < text_.size() && !is_delimiter(text_[end]) && end - pos_ < 24) ++end;
    return "'" + std::string(text_.substr(pos_, end - pos_)) + "'";
  }

  Error error(const std::string& message) const {
    return make_error(ErrorCode::Parse, filename_ + ":" + std::to_string(line_) + ": " + message);
  }

 private:
  std::string_view text_;
  std::string filename_;
  size_t pos_ = 0;
  int line_ = 1;
};

// Shortest of %.15g / %.17g that reads back to the same double, so text writers round-trip exactly.
inline void append_double(std::string& out, double v) {
  char buffer[32];
  int len = std::snprintf(buffer, sizeof buffer, "%.15g", v);
  if (std::strtod(buffer, nullptr) != v) len = std::snprintf(buffer, sizeof buffer, "%.17g", v);
  out.append(buffer, static_cast<size_t>(len));
}

inline void append_int(std::string& out, int64_t v) { out += std::to_string(v); }

}  // namespace io_detail
}  // namespace icomp
