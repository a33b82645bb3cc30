#pragma once
// The ranks of an MPI campaign (issue 21): `mpirun -n N agglo campaign CAMPAIGN.toml` shares a
// campaign's cases out over N ranks, on one machine or many. Every rank builds the same job list
// from the same files; rank 0 hands the jobs out one at a time, in the list's order (largest
// first), to whichever rank is free (itself included), collects their exit codes and writes the
// report. Each rank runs its job as a child `agglo` process with its own thread count.
// Built with MPI where CMake finds it (distribution_mpi.cpp); without it, or when agglo is not
// started by mpirun, there is no distribution and the campaign runs alone (distribution_none.cpp).
#include <string>
#include <vector>

#include "campaign.hpp"

namespace agglo {

class Distribution {
 public:
  virtual ~Distribution() = default;
  [[nodiscard]] virtual int rank() const = 0;
  [[nodiscard]] virtual int size() const = 0;
  [[nodiscard]] virtual int local_size() const = 0;  // the ranks on this machine
  [[nodiscard]] virtual std::string host() const = 0;
  // Runs each job once, on some rank, OMP_NUM_THREADS=threads. On rank 0: every job's exit code
  // (127: could not be started); elsewhere the codes of the rank's own jobs, -1 for the rest.
  virtual std::vector<int> run_jobs(const std::string& exe, const std::vector<Job>& jobs, int threads,
                                    const char* who) = 0;
  // Whether `ok` holds on every rank (a collective: every rank calls it).
  virtual bool all(bool ok) = 0;
};

// Starts MPI when this process is a rank of mpirun (its environment says so); call first in main.
void start_distribution(int* argc, char*** argv);
// Ends MPI where it was started; call last.
void end_distribution();
// The distribution, or null when agglo runs alone (no mpirun, one rank, or built without MPI).
Distribution* distribution();
// "MPI campaigns (Open MPI ...)" or "no MPI", for agglo --version.
std::string distribution_support();

}  // namespace agglo
