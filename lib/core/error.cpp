#include "core/error.h"

#include "core/interrupt.h"

#include <algorithm>
#include <cstdint>
#include <filesystem>

namespace retex {

// "<first line> (<subject>)" followed by any further lines of the message, so the
// first line always reads "what (file/flag)".
static std::string compose(const std::string& message, const std::string& subject) {
  if (subject.empty()) return message;
  const auto nl = std::min(message.find('\n'), message.size());
  std::string out;
  out.reserve(message.size() + subject.size() + 3);
  out.append(message, 0, nl).append(" (").append(subject).append(")").append(message, nl, std::string::npos);
  return out;
}

Error::Error(std::string message, std::string subject, SourceLocation loc)
    : std::runtime_error(compose(message, subject)),
      message_(std::move(message)),
      subject_(std::move(subject)),
      where_(fmt::format("{}:{}", std::filesystem::path(loc.file_name()).filename().string(),
                         loc.line())) {}

namespace {

// Length of the valid UTF-8 sequence at text[i], 0 when invalid.
std::size_t utf8Length(std::string_view text, std::size_t i) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char c = b(i);
  if (c < 0x80) return 1;
  std::size_t n = 0;
  std::uint32_t cp = 0;
  if ((c & 0xE0) == 0xC0) n = 2, cp = c & 0x1F;
  else if ((c & 0xF0) == 0xE0) n = 3, cp = c & 0x0F;
  else if ((c & 0xF8) == 0xF0) n = 4, cp = c & 0x07;
  else return 0;
  if (i + n > text.size()) return 0;
  for (std::size_t k = 1; k < n; ++k) {
    if ((b(i + k) & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (b(i + k) & 0x3F);
  }
  static const std::uint32_t kMin[5] = {0, 0, 0x80, 0x800, 0x10000};
  if (cp < kMin[n] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return n;
}

}  // namespace

bool validUtf8(std::string_view text) {
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t n = utf8Length(text, i);
    if (n == 0) return false;
    i += n;
  }
  return true;
}

std::string sanitized(std::string_view text, std::size_t max_chars, bool escape_backslash) {
  std::string out;
  std::size_t chars = 0, i = 0;
  for (; i < text.size() && chars < max_chars; ++chars) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    const std::size_t n = utf8Length(text, i);
    if (n == 0 || c < 0x20 || c == 0x7F || (escape_backslash && c == '\\')) {
      out += fmt::format("\\x{:02x}", c);
      ++i;
    } else {
      out.append(text.substr(i, n));
      i += n;
    }
  }
  if (i < text.size()) out += "...";
  return out;
}

int exitCodeFor(const std::exception& e) {
  if (const auto* i = dynamic_cast<const Interrupted*>(&e)) return 128 + i->signal();
  return dynamic_cast<const InvalidInput*>(&e) ? 2 : 1;
}

}  // namespace retex
