#pragma once
// The batch manifest (docs/batch.md): a JSON file listing jobs, each a `retex` command with
// its options exactly as the command line takes them, plus generators that expand into jobs
// (the cross product of file globs and value lists). parseManifest checks the structure and
// expands the generators; what a command accepts is checked by the caller (apps/retex),
// which knows the commands.
#include <cstddef>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace retex::batch {

namespace fs = std::filesystem;

// One option of a job as the manifest gives it: the flag ("--size") and its value (a string,
// number, boolean or array of strings / numbers; `true` = a flag given alone, `false` = not given).
struct JobOption {
  std::string flag;      // the option as the CLI names it, e.g. "--exemplar"
  nlohmann::json value;  // its value, checked to be one of the types above
};

// One job of the manifest, after generator expansion.
struct JobSpec {
  std::string name;                 // unique; the job's folder under <out>/jobs/
  std::string command;              // "synth", "transfer", "retexture image", ...
  std::vector<JobOption> options;   // in the manifest's order
  std::string where;                // "jobs[3]" or "generate[0] #12": for error messages
};

struct Manifest {
  fs::path file;              // the manifest file (for messages)
  fs::path base_dir;          // relative paths in the manifest are relative to this folder
  std::vector<JobSpec> jobs;  // "jobs" first, then each generator's expansion, in order
};

// Limits against manifests that would expand into an unreasonable number of jobs.
struct ManifestLimits {
  std::size_t max_jobs = 10'000'000;    // total jobs after expansion
  std::size_t max_glob_matches = 1'000'000;  // files one glob may match
  void check() const;                        // throws InvalidArgument naming the field
};

// Parses and checks the manifest text. `subject` names the file in errors; `base_dir` is where
// relative paths and globs are resolved. Throws InvalidInput "job '<name>': ..." /
// "<field>: ..." with the subject "<file> <field path>" (e.g. "m.json jobs[2].command").
Manifest parseManifest(const std::string& text, const fs::path& base_dir, const std::string& subject,
                       const ManifestLimits& limits = {});
// Reads and parses a manifest file (InvalidInput naming the file when unreadable).
Manifest readManifest(const fs::path& path);

// Whether `name` may be a job name: 1..100 characters of [A-Za-z0-9._-], not "." or "..",
// not starting with '.'.
bool validJobName(const std::string& name);

// The files that match `pattern` (relative to `base_dir` unless absolute): '*' and '?' in the
// last path component only; sorted. No match is an empty list.
std::vector<std::string> globFiles(const std::string& pattern, const fs::path& base_dir, std::size_t max_matches);

}  // namespace retex::batch
