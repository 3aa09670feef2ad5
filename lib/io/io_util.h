#pragma once
// Internal helpers shared by lib/io's readers and writers (not installed API).
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <string>
#include <string_view>
#include <system_error>

#include "core/error.h"
#include "core/fs.h"

namespace retex::io::detail {

// Lower-case extension including the dot (".png"), "" when none.
inline std::string lowerExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// InvalidInput (subject = path) unless `path` names an existing non-directory.
inline void checkInputPath(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InvalidInput("file does not exist", path.string());
  if (std::filesystem::is_directory(path, ec)) throw InvalidInput("expected a file, got a directory", path.string());
}

// Reads a whole input file; InvalidInput (subject = path) when it is missing,
// a directory, unreadable or empty.
inline std::string readInputFile(const std::filesystem::path& path) {
  std::string bytes = retex::readFile(path);
  if (bytes.empty()) throw InvalidInput("file is empty", path.string());
  return bytes;
}

// Full-token float parse: the whole of `token` must be a number. A leading '+'
// is accepted. Returns false for anything else (including partial parses).
inline bool parseFloat(std::string_view token, float& out) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, out);
  return ec == std::errc() && ptr == end;
}

inline bool parseDouble(std::string_view token, double& out) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, out);
  return ec == std::errc() && ptr == end;
}

// Full-token integer parse (leading '+' accepted).
template <typename Int>
inline bool parseInt(std::string_view token, Int& out) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, out);
  return ec == std::errc() && ptr == end;
}

// Splits `line` on spaces/tabs (and other ASCII whitespace) into views.
template <typename Out>
inline void splitWhitespace(std::string_view line, Out& tokens) {
  tokens.clear();
  size_t i = 0, n = line.size();
  while (i < n) {
    while (i < n && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    size_t start = i;
    while (i < n && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i > start) tokens.emplace_back(line.substr(start, i - start));
  }
}

inline std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

// "path:line" subject for parse errors.
inline std::string lineSubject(const std::filesystem::path& path, size_t line) {
  return path.string() + ":" + std::to_string(line);
}

// True when the byte string contains a NUL (a binary file given to a text parser).
inline bool looksBinary(std::string_view bytes) {
  return bytes.find('\0') != std::string_view::npos;
}

}  // namespace retex::io::detail
