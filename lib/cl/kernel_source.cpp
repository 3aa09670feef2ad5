#include "cl/kernel_source.h"

#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace retex::cl {

std::uint64_t fnv1a64(std::string_view data, std::uint64_t seed) {
  std::uint64_t h = seed;
  for (unsigned char c : data) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

std::string contentHash(std::string_view data) {
  static const char* digits = "0123456789abcdef";
  std::uint64_t h = fnv1a64(data);
  std::string out(16, '0');
  for (int i = 15; i >= 0; --i, h >>= 4) out[i] = digits[h & 15];
  return out;
}

namespace {

std::string readText(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open kernel source " + p.string());
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void splice(const std::filesystem::path& root, const std::string& name, std::set<std::string>& done,
            std::vector<std::string>& stack, std::string& out) {
  for (const auto& s : stack)
    if (s == name) throw std::runtime_error("kernel include cycle through " + name);
  if (done.count(name)) return;
  done.insert(name);
  stack.push_back(name);
  static const std::regex include_re(R"(^\s*#\s*include\s*"([^"]+)\"\s*$)");
  std::istringstream in(readText(root / name));
  std::string line;
  int lineno = 0;
  out += "#line 1 \"" + name + "\"\n";
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::smatch m;
    if (std::regex_match(line, m, include_re)) {
      splice(root, m[1].str(), done, stack, out);
      out += "#line " + std::to_string(lineno + 1) + " \"" + name + "\"\n";
    } else {
      out += line;
      out += '\n';
    }
  }
  stack.pop_back();
}

}  // namespace

std::string resolveKernelIncludes(const std::filesystem::path& root, const std::string& name) {
  std::set<std::string> done;
  std::vector<std::string> stack;
  std::string out;
  splice(root, name, done, stack, out);
  return out;
}

}  // namespace retex::cl
