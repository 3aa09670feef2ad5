#pragma once
// Error types shared by every layer. The CLI maps them to exit codes:
//   InvalidInput (and subclasses)  -> 2  "bad input: a file, a flag, an option value"
//   Error (everything else)        -> 1  "runtime failure: device, memory, I/O that should have worked"
#include <source_location>
#include <stdexcept>
#include <string>
#include <string_view>
#include <version>

#include <fmt/format.h>

namespace retex {

// std::source_location, or (clang 14 on libstdc++ 12, which lacks
// __builtin_source_location: the RETEX_FUZZ build) the same from the older builtins.
#if defined(__cpp_lib_source_location)
using SourceLocation = std::source_location;
#else
struct SourceLocation {
  static constexpr SourceLocation current(const char* file = __builtin_FILE(), unsigned line = __builtin_LINE()) {
    SourceLocation loc;
    loc.file_ = file;
    loc.line_ = line;
    return loc;
  }
  constexpr const char* file_name() const { return file_; }
  constexpr unsigned line() const { return line_; }

 private:
  const char* file_ = "";
  unsigned line_ = 0;
};
#endif

// Runtime failure. `what()` is "<message> (<subject>)" when a subject is set (the
// subject goes after the message's first line; later lines are details);
// `where()` is the file:line that raised it (for logs, not for users).
class Error : public std::runtime_error {
 public:
  Error(std::string message, std::string subject = {},
        SourceLocation loc = SourceLocation::current());
  const std::string& message() const { return message_; }
  const std::string& subject() const { return subject_; }
  const std::string& where() const { return where_; }

 private:
  std::string message_, subject_, where_;
};

// The user gave something unusable: unreadable/corrupt file, wrong size,
// empty mask, bad flag value. Exit code 2.
class InvalidInput : public Error {
 public:
  using Error::Error;
};

// An options struct rejected a field (subject = the field's name).
class InvalidArgument : public InvalidInput {
 public:
  using InvalidInput::InvalidInput;
};

// A device or host allocation failed. Exit code 1.
class OutOfMemory : public Error {
 public:
  using Error::Error;
};

// Text from a file made safe to quote in a message: control bytes, bytes of invalid UTF-8
// and (unless `escape_backslash` is false) backslashes as \xNN escapes, cut to `max_chars`
// characters with "..." after.
std::string sanitized(std::string_view text, std::size_t max_chars = 64, bool escape_backslash = true);

// True when `text` is valid UTF-8 (no overlong forms, surrogates or code points > U+10FFFF).
bool validUtf8(std::string_view text);

// Exit code the CLI uses for this exception: 2 for bad input, 128 + signal for
// Interrupted (core/interrupt.h), 1 otherwise.
int exitCodeFor(const std::exception& e);

}  // namespace retex

// RETEX_CHECK(cond, fmt, args...): internal invariant -> retex::Error.
#define RETEX_CHECK(cond, ...)                                        \
  do {                                                                \
    if (!(cond)) throw ::retex::Error(fmt::format(__VA_ARGS__));      \
  } while (0)

// RETEX_CHECK_INPUT(cond, subject, fmt, args...): bad user input -> retex::InvalidInput.
#define RETEX_CHECK_INPUT(cond, subject, ...)                                      \
  do {                                                                             \
    if (!(cond)) throw ::retex::InvalidInput(fmt::format(__VA_ARGS__), (subject)); \
  } while (0)

// RETEX_CHECK_ARG(cond, field, fmt, args...): options field out of range -> retex::InvalidArgument.
#define RETEX_CHECK_ARG(cond, field, ...)                                             \
  do {                                                                                \
    if (!(cond)) throw ::retex::InvalidArgument(fmt::format(__VA_ARGS__), (field));   \
  } while (0)
