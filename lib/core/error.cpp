#include "core/error.h"

#include <algorithm>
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

int exitCodeFor(const std::exception& e) {
  return dynamic_cast<const InvalidInput*>(&e) ? 2 : 1;
}

}  // namespace retex
