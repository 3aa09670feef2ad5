#include "batch/manifest.h"

#include <algorithm>
#include <set>

#include <fmt/format.h>

#include "core/error.h"
#include "core/fs.h"

namespace retex::batch {

namespace {

using ojson = nlohmann::ordered_json;

// Errors name the manifest file and the field: "(m.json jobs[2].command)".
struct Ctx {
  std::string subject;
  const ManifestLimits& limits;
  fs::path base_dir;
  [[noreturn]] void fail(const std::string& field, const std::string& message) const {
    throw InvalidInput(message, subject + " " + field);
  }
};

std::string typeName(const ojson& v) {
  if (v.is_object()) return "an object";
  if (v.is_array()) return "an array";
  if (v.is_string()) return "a string";
  if (v.is_boolean()) return "a boolean";
  if (v.is_number()) return "a number";
  return "null";
}

void onlyKeys(const Ctx& c, const ojson& obj, const std::string& field, std::initializer_list<const char*> keys) {
  for (const auto& item : obj.items()) {
    const std::string& k = item.key();  // a named reference: clang 14 cannot capture a structured binding
    if (std::none_of(keys.begin(), keys.end(), [&](const char* a) { return k == a; }))
      c.fail(field + "." + sanitized(k, 40), fmt::format("unknown key '{}'", sanitized(k, 40)));
  }
}

const std::string& stringField(const Ctx& c, const ojson& obj, const char* key, const std::string& field,
                               const std::string& who) {
  if (!obj.contains(key)) c.fail(field + "." + key, fmt::format("{}'{}' is required", who, key));
  const ojson& v = obj.at(key);
  if (!v.is_string() || v.get_ref<const std::string&>().empty())
    c.fail(field + "." + key, fmt::format("{}'{}' must be a non-empty string, got {}", who, key, typeName(v)));
  const std::string& s = v.get_ref<const std::string&>();
  if (!validUtf8(s)) c.fail(field + "." + key, fmt::format("{}'{}' is not valid UTF-8", who, key));
  return s;
}

bool scalarValue(const ojson& v) { return v.is_string() || v.is_number() || v.is_boolean(); }

// Options: an object of flag -> value.
std::vector<JobOption> readOptions(const Ctx& c, const ojson& job, const std::string& field, const std::string& who) {
  std::vector<JobOption> out;
  if (!job.contains("options")) return out;
  const ojson& o = job.at("options");
  if (!o.is_object()) c.fail(field + ".options", fmt::format("{}'options' must be an object, got {}", who, typeName(o)));
  for (const auto& [flag, v] : o.items()) {
    const std::string f = field + ".options." + sanitized(flag, 40);
    if (flag.size() < 2 || flag[0] != '-' || !validUtf8(flag) || flag.find_first_of(" \t\n=") != std::string::npos)
      c.fail(f, fmt::format("{}option '{}' must be a flag such as \"--size\"", who, sanitized(flag, 40)));
    if (v.is_array()) {
      if (v.empty()) c.fail(f, fmt::format("{}option {}: an empty array", who, flag));
      for (const auto& e : v)
        if (!(e.is_string() || e.is_number()))
          c.fail(f, fmt::format("{}option {}: array items must be strings or numbers, got {}", who, flag, typeName(e)));
    } else if (!scalarValue(v)) {
      c.fail(f, fmt::format("{}option {} must be a string, number, boolean or array, got {}", who, flag, typeName(v)));
    }
    for (const auto& e : v.is_array() ? v : ojson::array({v}))
      if (e.is_string() && !validUtf8(e.get_ref<const std::string&>()))
        c.fail(f, fmt::format("{}option {} is not valid UTF-8", who, flag));
    out.push_back({flag, nlohmann::json::parse(v.dump())});
  }
  return out;
}

// One generator variable's values.
std::vector<std::string> variableValues(const Ctx& c, const ojson& v, const std::string& f) {
  std::vector<std::string> out;
  auto addList = [&](const ojson& list) {
    for (const auto& e : list) {
      if (!e.is_string() && !e.is_number()) c.fail(f, fmt::format("values must be strings or numbers, got {}", typeName(e)));
      out.push_back(e.is_string() ? e.get<std::string>() : e.dump());
    }
  };
  if (v.is_array()) {
    addList(v);
  } else if (v.is_object()) {
    onlyKeys(c, v, f, {"glob", "values"});
    if (v.contains("glob") == v.contains("values")) c.fail(f, "give exactly one of 'glob' or 'values'");
    if (v.contains("values")) {
      if (!v["values"].is_array()) c.fail(f + ".values", "'values' must be an array");
      addList(v["values"]);
    } else {
      if (!v["glob"].is_string() || v["glob"].get_ref<const std::string&>().empty())
        c.fail(f + ".glob", "'glob' must be a non-empty string");
      const std::string pattern = v["glob"].get<std::string>();
      out = globFiles(pattern, c.base_dir, c.limits.max_glob_matches);
      if (out.empty()) c.fail(f + ".glob", fmt::format("no file matches '{}'", sanitized(pattern, 200)));
    }
  } else {
    c.fail(f, fmt::format("a variable must be an array or an object with 'glob' or 'values', got {}", typeName(v)));
  }
  if (out.empty()) c.fail(f, "the variable has no values");
  return out;
}

bool validVariableName(const std::string& s) {
  if (s.empty() || s.size() > 40 || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  return std::all_of(s.begin(), s.end(), [](char ch) { return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_'; });
}

// "{var}", "{var.stem}", "{var.name}" in `text` replaced from the current binding.
std::string expand(const Ctx& c, const std::string& text, const std::vector<std::string>& names,
                   const std::vector<std::string>& values, const std::string& f) {
  std::string out;
  for (size_t i = 0; i < text.size();) {
    if (text[i] != '{') {
      out += text[i++];
      continue;
    }
    const size_t close = text.find('}', i);
    if (close == std::string::npos) c.fail(f, fmt::format("unclosed '{{' in '{}'", sanitized(text, 100)));
    std::string key = text.substr(i + 1, close - i - 1), part;
    if (const size_t dot = key.find('.'); dot != std::string::npos) {
      part = key.substr(dot + 1);
      key = key.substr(0, dot);
    }
    const auto it = std::find(names.begin(), names.end(), key);
    if (it == names.end())
      c.fail(f, fmt::format("'{{{}}}' names no variable of 'for_each'", sanitized(key, 40)));
    const std::string& value = values[size_t(it - names.begin())];
    if (part.empty()) out += value;
    else if (part == "stem") out += fs::path(value).stem().string();
    else if (part == "name") out += fs::path(value).filename().string();
    else c.fail(f, fmt::format("'{{{}.{}}}': the parts are .stem and .name", key, sanitized(part, 20)));
    i = close + 1;
  }
  return out;
}

nlohmann::json expandValue(const Ctx& c, const nlohmann::json& v, const std::vector<std::string>& names,
                           const std::vector<std::string>& values, const std::string& f) {
  if (v.is_string()) return expand(c, v.get<std::string>(), names, values, f);
  if (v.is_array()) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& e : v) out.push_back(expandValue(c, e, names, values, f));
    return out;
  }
  return v;
}

}  // namespace

bool validJobName(const std::string& name) {
  if (name.empty() || name.size() > 100 || name[0] == '.') return false;
  return std::all_of(name.begin(), name.end(), [](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '_' || ch == '-';
  });
}

namespace {
bool wildcardMatch(const char* p, const char* s) {
  if (*p == 0) return *s == 0;
  if (*p == '*') return wildcardMatch(p + 1, s) || (*s && wildcardMatch(p, s + 1));
  if (*s && (*p == '?' || *p == *s)) return wildcardMatch(p + 1, s + 1);
  return false;
}
}  // namespace

std::vector<std::string> globFiles(const std::string& pattern, const fs::path& base_dir, std::size_t max_matches) {
  const fs::path p(pattern);
  const std::string leaf = p.filename().string();
  const fs::path parent = p.parent_path();
  if (parent.string().find_first_of("*?") != std::string::npos)
    throw InvalidInput(fmt::format("'{}': wildcards are allowed in the last path component only", sanitized(pattern, 200)),
                       "glob");
  // A pattern of several '*' against a long name backtracks: bound the pattern.
  if (std::count(leaf.begin(), leaf.end(), '*') > 8)
    throw InvalidInput(fmt::format("'{}': at most 8 '*' in a pattern", sanitized(pattern, 200)), "glob");
  const fs::path dir = parent.is_absolute() ? parent : base_dir / parent;
  std::vector<std::string> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name[0] == '.' && leaf[0] != '.') continue;
    if (!wildcardMatch(leaf.c_str(), name.c_str())) continue;
    out.push_back((parent / name).string());
    if (out.size() > max_matches)
      throw InvalidInput(fmt::format("'{}' matches more than {} files", sanitized(pattern, 200), max_matches), "glob");
  }
  std::sort(out.begin(), out.end());
  return out;
}

void ManifestLimits::check() const {
  if (max_jobs < 1) throw InvalidArgument("max_jobs must be >= 1", "max_jobs");
  if (max_glob_matches < 1) throw InvalidArgument("max_glob_matches must be >= 1", "max_glob_matches");
}

Manifest parseManifest(const std::string& text, const fs::path& base_dir, const std::string& subject,
                       const ManifestLimits& limits) {
  limits.check();
  Ctx c{subject, limits, base_dir};
  ojson root;
  try {
    root = ojson::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InvalidInput(fmt::format("not valid JSON: {}", sanitized(e.what(), 200)), subject);
  }
  if (!root.is_object()) throw InvalidInput(fmt::format("the manifest must be a JSON object, got {}", typeName(root)), subject);
  onlyKeys(c, root, "", {"retex_batch", "jobs", "generate", "description"});
  if (!root.contains("retex_batch") || !root["retex_batch"].is_number_integer() || root["retex_batch"].get<long long>() != 1)
    c.fail("retex_batch", "'retex_batch' must be 1 (the manifest format version)");
  Manifest m;
  m.base_dir = base_dir;
  std::set<std::string> names;
  auto addJob = [&](JobSpec job, const std::string& field) {
    if (!validJobName(job.name))
      c.fail(field + ".name", fmt::format("job name '{}' must be 1..100 characters of A-Z a-z 0-9 . _ - (not starting with '.')",
                                          sanitized(job.name, 100)));
    if (!names.insert(job.name).second)
      c.fail(field + ".name", fmt::format("job '{}': duplicated output name (another job has this name)", job.name));
    if (m.jobs.size() >= limits.max_jobs) c.fail(field, fmt::format("more than {} jobs", limits.max_jobs));
    m.jobs.push_back(std::move(job));
  };
  if (root.contains("jobs")) {
    const ojson& jobs = root["jobs"];
    if (!jobs.is_array()) c.fail("jobs", fmt::format("'jobs' must be an array, got {}", typeName(jobs)));
    for (size_t i = 0; i < jobs.size(); ++i) {
      const std::string field = fmt::format("jobs[{}]", i);
      const ojson& j = jobs[i];
      if (!j.is_object()) c.fail(field, fmt::format("a job must be an object, got {}", typeName(j)));
      onlyKeys(c, j, field, {"name", "command", "options"});
      JobSpec job;
      job.name = stringField(c, j, "name", field, "");
      const std::string who = fmt::format("job '{}': ", sanitized(job.name, 100));
      job.command = stringField(c, j, "command", field, who);
      job.options = readOptions(c, j, field, who);
      job.where = field;
      addJob(std::move(job), field);
    }
  }
  if (root.contains("generate")) {
    const ojson& gens = root["generate"];
    if (!gens.is_array()) c.fail("generate", fmt::format("'generate' must be an array, got {}", typeName(gens)));
    for (size_t g = 0; g < gens.size(); ++g) {
      const std::string field = fmt::format("generate[{}]", g);
      const ojson& gen = gens[g];
      if (!gen.is_object()) c.fail(field, fmt::format("a generator must be an object, got {}", typeName(gen)));
      onlyKeys(c, gen, field, {"name", "command", "for_each", "options"});
      const std::string name_template = stringField(c, gen, "name", field, "");
      const std::string command = stringField(c, gen, "command", field, "");
      const std::vector<JobOption> options = readOptions(c, gen, field, "");
      if (!gen.contains("for_each") || !gen["for_each"].is_object() || gen["for_each"].empty())
        c.fail(field + ".for_each", "'for_each' must be an object of variable -> values (glob, values or a list)");
      std::vector<std::string> vars;
      std::vector<std::vector<std::string>> values;
      for (const auto& [var, v] : gen["for_each"].items()) {
        const std::string f = field + ".for_each." + sanitized(var, 40);
        if (!validVariableName(var)) c.fail(f, fmt::format("variable name '{}' must be [A-Za-z_][A-Za-z0-9_]*", sanitized(var, 40)));
        vars.push_back(var);
        values.push_back(variableValues(c, v, f));
      }
      // Cross product, the first variable outermost.
      std::size_t total = 1;
      for (const auto& v : values) {
        if (total > limits.max_jobs / v.size()) c.fail(field + ".for_each", fmt::format("expands to more than {} jobs", limits.max_jobs));
        total *= v.size();
      }
      std::vector<std::size_t> at(vars.size(), 0);
      for (std::size_t n = 0; n < total; ++n) {
        std::vector<std::string> binding(vars.size());
        for (size_t k = 0; k < vars.size(); ++k) binding[k] = values[k][at[k]];
        JobSpec job;
        job.where = fmt::format("{} #{}", field, n);
        job.name = expand(c, name_template, vars, binding, field + ".name");
        job.command = command;
        for (const auto& o : options)
          job.options.push_back({o.flag, expandValue(c, o.value, vars, binding, field + ".options." + o.flag)});
        addJob(std::move(job), field);
        for (size_t k = vars.size(); k-- > 0;) {
          if (++at[k] < values[k].size()) break;
          at[k] = 0;
        }
      }
    }
  }
  if (m.jobs.empty()) c.fail("jobs", "the manifest has no jobs ('jobs' and 'generate' are empty or absent)");
  return m;
}

Manifest readManifest(const fs::path& path) {
  const std::string text = readFile(path);
  const fs::path base = fs::absolute(path).parent_path();
  Manifest m = parseManifest(text, base, path.string());
  m.file = path;
  return m;
}

}  // namespace retex::batch
