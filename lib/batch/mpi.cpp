#include "batch/mpi.h"

#include <cstdlib>
#include <deque>

#include <fmt/format.h>

#include "core/error.h"
#include "core/interrupt.h"

#ifdef RETEX_HAVE_MPI
#include <mpi.h>
#endif

namespace retex::batch {

bool launchedUnderMpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
    if (std::getenv(v)) return true;
  return false;
}

#ifndef RETEX_HAVE_MPI

bool mpiBuilt() { return false; }

RunStats runMpi(const std::vector<Job>&, const RunSettings&, const std::vector<std::string>&, const InProcessRunner&,
                bool*) {
  throw Error("this retex was built without MPI (install libopenmpi-dev and rebuild)", "mpirun");
}

#else

bool mpiBuilt() { return true; }

namespace {

constexpr int kTagResult = 1, kTagJob = 2, kTagStop = 3;

std::string recvString(int source, int tag, MPI_Status* st) {
  MPI_Status probe;
  MPI_Probe(source, tag, MPI_COMM_WORLD, &probe);
  int n = 0;
  MPI_Get_count(&probe, MPI_CHAR, &n);
  std::string s(std::size_t(n), '\0');
  MPI_Recv(s.data(), n, MPI_CHAR, probe.MPI_SOURCE, probe.MPI_TAG, MPI_COMM_WORLD, st);
  return s;
}

void sendString(const std::string& s, int dest, int tag) {
  MPI_Send(s.data(), int(s.size()), MPI_CHAR, dest, tag, MPI_COMM_WORLD);
}

double nowMs() { return MPI_Wtime() * 1000.0; }

}  // namespace

RunStats runMpi(const std::vector<Job>& jobs, const RunSettings& settings_in, const std::vector<std::string>& devices,
                const InProcessRunner& run, bool* root) {
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (!initialized) MPI_Init(nullptr, nullptr);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  if (root) *root = rank == 0;
  if (size < 2) {
    MPI_Finalize();
    throw InvalidInput("an MPI run needs at least 2 ranks (rank 0 hands out the jobs)", "mpirun -np");
  }
  // The rank on its host, for --device-map.
  MPI_Comm local;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank, MPI_INFO_NULL, &local);
  int local_rank = 0;
  MPI_Comm_rank(local, &local_rank);
  MPI_Comm_free(&local);
  RunSettings settings = settings_in;
  if (!devices.empty()) settings.device = devices[std::size_t(local_rank) % devices.size()];
  RunStats st;
  st.total = jobs.size();
  const double start = nowMs();
  const bool tty = false;
  (void)tty;
  if (rank != 0) {
    nlohmann::json ready{{"ready", true}, {"rank", rank}, {"device", settings.device}};
    sendString(ready.dump(), 0, kTagResult);
    for (;;) {
      MPI_Status probe;
      MPI_Probe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &probe);
      if (probe.MPI_TAG == kTagStop) {
        char dummy;
        MPI_Recv(&dummy, 0, MPI_CHAR, 0, kTagStop, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        break;
      }
      MPI_Status s;
      const Job job = Job::fromJson(nlohmann::json::parse(recvString(0, kTagJob, &s)));
      Outcome o = executeJob(job, settings, run);
      st.add(o);
      if (o.status == "interrupted") MPI_Abort(MPI_COMM_WORLD, 128 + interruptSignal());
      sendString(o.toJson().dump(-1, ' ', false, nlohmann::json::error_handler_t::replace), 0, kTagResult);
    }
    st.elapsed_ms = nowMs() - start;
    MPI_Finalize();
    return st;
  }
  Scheduler sched(jobs);
  std::deque<int> idle;
  std::vector<long> per_rank(std::size_t(size), 0);
  while (!sched.allFinished()) {
    MPI_Status s;
    const nlohmann::json msg = nlohmann::json::parse(recvString(MPI_ANY_SOURCE, kTagResult, &s));
    if (!msg.contains("ready")) {
      const Outcome o = Outcome::fromJson(msg);
      st.add(o);
      ++per_rank[std::size_t(s.MPI_SOURCE)];
      for (const auto& b : sched.finish(o)) st.add(b);
      st.elapsed_ms = nowMs() - start;
      if (!settings.quiet) {
        std::fprintf(stderr, "%s\n", st.line().c_str());
        std::fflush(stderr);
      }
    }
    idle.push_back(s.MPI_SOURCE);
    while (!idle.empty()) {
      const auto next = sched.next();
      if (!next) break;
      sendString(jobs[*next].toJson().dump(), idle.front(), kTagJob);
      idle.pop_front();
    }
    if (std::size_t(idle.size()) == std::size_t(size - 1) && !sched.allFinished())
      throw Error("batch: no job is ready and none runs");
  }
  // Every worker ends idle (it sent its last outcome): stop them all.
  while (std::size_t(idle.size()) < std::size_t(size - 1)) {
    MPI_Status s;
    recvString(MPI_ANY_SOURCE, kTagResult, &s);
    idle.push_back(s.MPI_SOURCE);
  }
  for (int r = 1; r < size; ++r) MPI_Send(nullptr, 0, MPI_CHAR, r, kTagStop, MPI_COMM_WORLD);
  st.elapsed_ms = nowMs() - start;
  MPI_Finalize();
  return st;
}

#endif

}  // namespace retex::batch
