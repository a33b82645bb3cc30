// The build without MPI (distribution.hpp): a campaign always runs alone.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "distribution.hpp"
#include "process.hpp"

namespace agglo {

// Started by mpirun with several ranks, this build would run the campaign once per rank, all in
// one folder: refused, with what to do.
void start_distribution(int*, char***) {
  if (const int ranks = mpirun_ranks(); ranks > 1) {
    std::fprintf(stderr, "agglo: error: started by mpirun as one of %d ranks, but this agglo was built without MPI "
                         "(install libopenmpi-dev, scripts/install-deps does, and rebuild)\n", ranks);
    std::exit(2);
  }
}
void end_distribution() {}
Distribution* distribution() { return nullptr; }
std::string distribution_support() { return "no MPI"; }


}  // namespace agglo
