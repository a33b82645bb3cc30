#pragma once
#include <string>
#include <utility>
#include <vector>

namespace agglo {

// A child `agglo` process: its arguments after the executable and the file for its output.
struct Job {
  std::string name;
  std::vector<std::string> args;
  std::string log;
  long after = -1;  // the index of a job that must end before this one starts (its packing); -1: none
};

// The order the jobs start in: the first not yet started whose `after` has ended (failed or not:
// a case whose packing failed packs for itself, or fails on its own).
class JobQueue {
 public:
  explicit JobQueue(const std::vector<Job>& jobs);
  // The next job to start, or -1 when none is ready now.
  long take();
  void finish(std::size_t job);
  [[nodiscard]] bool all_started() const { return first_ == started_.size(); }

 private:
  const std::vector<Job>& jobs_;
  std::vector<char> started_, finished_;
  std::size_t first_ = 0;  // every job before it has started
};
// Runs the jobs, `slots` at a time, each child with OMP_NUM_THREADS=threads, without a shell
// (posix_spawn). Returns the exit code of each job.
std::vector<int> run_jobs(const std::string& exe, const std::vector<Job>& jobs, int slots, int threads,
                          const char* who = "campaign");

// The line a finished job gets on stderr: "WHO: NAME done|FAILED[ on rank R] in T s (DONE/TOTAL,
// ETA E s)", the ETA from the mean time per finished job so far (`elapsed` since the round began);
// rank < 0 leaves the rank out (a campaign on one machine).
void report_job_end(const char* who, const std::string& name, int code, int rank, double took, double elapsed,
                    std::size_t done, std::size_t total);

// The threads a campaign (or validate) may use in all: OMP_NUM_THREADS when set, else every core.
int thread_budget();

// Command-line overrides of a campaign file: --out, --set (after the file's [set]), --jobs.
struct CampaignOptions {
  std::string out;
  std::vector<std::pair<std::string, std::string>> sets;
  int jobs = 0;  // cases at once; 0 = [campaign] parallel, else one per thread of the budget
  // --shard I/N: run only the I-th of N disjoint sets of cases (1 <= I <= N), for a scheduler's
  // job array; 0/0 runs every case. Shards run side by side in the campaign's folder; a campaign
  // run without --shard afterwards finds their cases completed and writes the report.
  int shard_index = 0, shard_count = 0;
};
// "I/N" as (I, N); an InputError naming `option` unless 1 <= I <= N.
std::pair<int, int> parse_shard(const std::string& text, const std::string& option = "--shard");

// `agglo campaign CAMPAIGN.toml`: packs each (shape, seed) once, runs the cases as child
// `agglo run` processes, several at once within the thread budget (cases side by side on one
// thread each is the better use of cores: they share nothing), skips those already completed,
// writes campaign.csv. Returns the exit code (non-zero when a case failed). The cases sharing a
// packing stay together, in one shard; packings and cases start largest first.
int run_campaign(const std::string& campaign_path, const std::string& self_exe, const CampaignOptions& options = {});
}  // namespace agglo
