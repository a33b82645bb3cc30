// MPI campaigns (distribution.hpp): rank 0 hands the jobs out as ranks become free, each as soon
// as the job it waits for (its packing) has ended. Messages carry job indices only (every rank
// holds the same list); each call of run_jobs is a round of its own tags, so a rank that has gone
// on to a later round is not answered from the one before.
#include <mpi.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <thread>

#include "distribution.hpp"
#include "process.hpp"

namespace agglo {

namespace {

constexpr int wait_job = -2;  // rank 0's answer while no job is ready

class MpiDistribution final : public Distribution {
 public:
  MpiDistribution() {
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
    MPI_Comm local;
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &local);
    MPI_Comm_size(local, &local_size_);
    MPI_Comm_free(&local);
    char name[MPI_MAX_PROCESSOR_NAME];
    int length = 0;
    MPI_Get_processor_name(name, &length);
    host_.assign(name, static_cast<std::size_t>(length));
  }
  [[nodiscard]] int rank() const override { return rank_; }
  [[nodiscard]] int size() const override { return size_; }
  [[nodiscard]] int local_size() const override { return local_size_; }
  [[nodiscard]] std::string host() const override { return host_; }

  bool all(bool ok) override {
    int mine = ok ? 1 : 0, every = 0;
    MPI_Allreduce(&mine, &every, 1, MPI_INT, MPI_LAND, MPI_COMM_WORLD);
    return every != 0;
  }

  std::vector<int> run_jobs(const std::string& exe, const std::vector<Job>& jobs, int threads,
                            const char* who) override {
    ++round_;
    const int request_tag = 2 * round_, job_tag = 2 * round_ + 1;
    const std::vector<std::string> env = environment_without(
        environment_with("OMP_NUM_THREADS", std::to_string(threads)), mpi_environment_prefixes());
    auto start = [&](int job) {
      std::vector<std::string> argv = {exe};
      argv.insert(argv.end(), jobs[static_cast<std::size_t>(job)].args.begin(),
                  jobs[static_cast<std::size_t>(job)].args.end());
      return start_process(argv, jobs[static_cast<std::size_t>(job)].log, &env);
    };
    const int n = static_cast<int>(jobs.size());
    std::vector<int> codes(jobs.size(), -1);
    if (rank_ != 0) {
      // ask for a job, run it, report it with the next request, until rank 0 answers -1 (-2: none
      // is ready yet, ask again)
      int message[2] = {-1, 0};
      for (;;) {
        MPI_Send(message, 2, MPI_INT, 0, request_tag, MPI_COMM_WORLD);
        int job = -1;
        MPI_Recv(&job, 1, MPI_INT, 0, job_tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        message[0] = -1;
        message[1] = 0;
        if (job == wait_job) {
          std::this_thread::sleep_for(std::chrono::milliseconds(50));
          continue;
        }
        if (job < 0 || job >= n) break;
        const pid_t pid = start(job);
        const int code = pid < 0 ? 127 : wait_process(pid);
        codes[static_cast<std::size_t>(job)] = code;
        message[0] = job;
        message[1] = code;
      }
      return codes;
    }
    // rank 0: runs jobs itself, one at a time, and answers the others' requests between
    using clock = std::chrono::steady_clock;
    const auto round_start = clock::now();
    std::vector<clock::time_point> started(jobs.size());
    std::vector<int> ran_on(jobs.size(), 0);
    JobQueue queue(jobs);
    int done = 0, retired = 0;
    pid_t local_pid = -1;
    int local_job = -1;
    auto finished = [&](int job, int code) {
      codes[static_cast<std::size_t>(job)] = code;
      queue.finish(static_cast<std::size_t>(job));
      ++done;
      report_job_end(who, jobs[static_cast<std::size_t>(job)].name, code, ran_on[static_cast<std::size_t>(job)],
                     std::chrono::duration<double>(clock::now() - started[static_cast<std::size_t>(job)]).count(),
                     std::chrono::duration<double>(clock::now() - round_start).count(), static_cast<std::size_t>(done),
                     static_cast<std::size_t>(n));
    };
    // the next ready job for rank `to`; wait_job while the rest wait for a packing, -1 when every
    // job has started
    auto hand_out = [&](int to) {
      const long next = queue.take();
      const int job = next >= 0 ? static_cast<int>(next) : queue.all_started() ? -1 : wait_job;
      if (job >= 0) {
        started[static_cast<std::size_t>(job)] = clock::now();
        ran_on[static_cast<std::size_t>(job)] = to;
        std::fprintf(stderr, "%s: started %s on rank %d\n", who, jobs[static_cast<std::size_t>(job)].name.c_str(), to);
      }
      return job;
    };
    while (done < n || retired < size_ - 1) {
      bool progressed = false;
      if (local_pid < 0 && !queue.all_started()) {
        const int job = hand_out(0);
        if (job >= 0) {
          local_job = job;
          local_pid = start(local_job);
          if (local_pid < 0) finished(local_job, 127);
          progressed = true;
        }
      }
      int flag = 0;
      MPI_Status status;
      MPI_Iprobe(MPI_ANY_SOURCE, request_tag, MPI_COMM_WORLD, &flag, &status);
      if (flag) {
        int message[2];
        MPI_Recv(message, 2, MPI_INT, status.MPI_SOURCE, request_tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        if (message[0] >= 0 && message[0] < n) finished(message[0], message[1]);
        int job = hand_out(status.MPI_SOURCE);
        if (job == -1) ++retired;
        MPI_Send(&job, 1, MPI_INT, status.MPI_SOURCE, job_tag, MPI_COMM_WORLD);
        progressed = true;
      }
      if (local_pid > 0) {
        const ChildExit e = poll_process(local_pid);
        if (e.pid != 0) {
          finished(local_job, e.pid < 0 ? -1 : e.code);
          local_pid = -1;
          progressed = true;
        }
      }
      if (!progressed) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return codes;
  }

 private:
  int rank_ = 0, size_ = 1, local_size_ = 1, round_ = 0;
  std::string host_;
};

bool mpi_started = false;
std::unique_ptr<MpiDistribution> the_distribution;

}  // namespace

void start_distribution(int* argc, char*** argv) {
  if (mpirun_ranks() == 0) return;
  MPI_Init(argc, argv);
  mpi_started = true;
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  if (size > 1) the_distribution = std::make_unique<MpiDistribution>();
}

void end_distribution() {
  the_distribution.reset();
  if (mpi_started) MPI_Finalize();
  mpi_started = false;
}

Distribution* distribution() { return the_distribution.get(); }

std::string distribution_support() {
  char version[MPI_MAX_LIBRARY_VERSION_STRING];
  int length = 0;
  MPI_Get_library_version(version, &length);
  std::string v(version, static_cast<std::size_t>(length));
  if (const auto cut = v.find_first_of(",\n"); cut != std::string::npos) v.resize(cut);
  return "MPI campaigns (" + v + ")";
}


}  // namespace agglo
