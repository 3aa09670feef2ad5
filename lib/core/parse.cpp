#include "core/parse.h"

#include <cerrno>
#include <cstdlib>

namespace retex {

namespace {
bool blank(char c) { return c == ' ' || c == '\t'; }
}  // namespace

std::optional<double> parseNumber(std::string_view item) {
  size_t a = 0, b = item.size();
  while (a < b && blank(item[a])) ++a;
  while (b > a && blank(item[b - 1])) --b;
  if (a == b) return std::nullopt;
  const std::string s(item.substr(a, b - a));  // NUL-terminated for strtod
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size()) return std::nullopt;
  // Out of range: strtod gives +-HUGE_VAL (an overflow; callers see it as not finite) or a
  // denormal / zero (an underflow: a usable number).
  return v;
}

std::optional<std::vector<double>> parseNumberList(std::string_view text, std::string* bad) {
  std::vector<double> v;
  if (text.empty()) return v;
  size_t start = 0;
  while (true) {
    const size_t comma = text.find(',', start);
    const std::string_view item = text.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    const std::optional<double> x = parseNumber(item);
    if (!x) {
      if (bad) *bad = std::string(item);
      return std::nullopt;
    }
    v.push_back(*x);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return v;
}

}  // namespace retex
