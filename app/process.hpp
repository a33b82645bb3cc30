#pragma once
// Child processes without a shell (posix_spawn): arguments reach the program as they are, so
// paths and values need no quoting. The CLI's plumbing: child `agglo` runs of a campaign or a
// validation, and ffmpeg for movies.
#include <sys/types.h>

#include <string>
#include <vector>

namespace agglo {

// The parent's environment ("NAME=value" entries) with `name` set to `value`.
std::vector<std::string> environment_with(const std::string& name, const std::string& value);

// `env` without the entries whose names start with one of `prefixes` (a rank's MPI variables,
// which a child agglo must not see: it would take itself for a rank).
std::vector<std::string> environment_without(std::vector<std::string> env, const std::vector<std::string>& prefixes);
// The names' starts of MPI ranks' variables (Open MPI, PMIx, PMI, MPICH's hydra).
const std::vector<std::string>& mpi_environment_prefixes();

// The ranks of the mpirun (Open MPI, MPICH's hydra, PMIx, SLURM's srun) that started this
// process, from its environment: 0 when no mpirun did, 1 when its variables give no world size.
int mpirun_ranks();

// Starts argv[0] (a path: PATH is not searched) with `env` (the parent's environment when
// null), stdout and stderr to `log` (created or truncated; the parent's when empty).
// Returns the child's pid, or -1 when it could not be started.
pid_t start_process(const std::vector<std::string>& argv, const std::string& log = {},
                    const std::vector<std::string>* env = nullptr);

// Exit codes: the child's own, 128 when a signal ended it, -1 when it could not be waited for.
int wait_process(pid_t pid);
struct ChildExit {
  pid_t pid = -1;  // <= 0: there was no child to wait for
  int code = 0;   // as wait_process's
};
// Waits for whichever child ends first, so several can run at once.
ChildExit wait_any_process();
// Whether `pid` has ended, without waiting: pid 0 while it runs.
ChildExit poll_process(pid_t pid);

// start_process, then wait_process; -1 when the program could not be started.
int run_process(const std::vector<std::string>& argv, const std::string& log = {},
                const std::vector<std::string>* env = nullptr);

}  // namespace agglo
