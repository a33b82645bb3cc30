#pragma once
// The commands of the agglo CLI as functions: main.cpp parses the command line and calls them, the
// Python module (python/src/core.cpp) calls run_case and resume_case in process. Each returns the
// exit status; bad input throws agglo::InputError, a failed simulation agglo::SimulationError, a
// failed write agglo::OutputError (main.cpp maps them to 2, 3 and 5).
#include <string>
#include <utility>
#include <vector>

namespace agglo::commands {

// --set KEY=VALUE, in order
std::vector<std::pair<std::string, std::string>> parse_sets(const std::vector<std::string>& sets);
// -1: errors and warnings only (-q); 0: info lines, progress every 10 % in batch jobs; 1: every 1 % (-v)
void set_verbosity(int level);

// agglo run CASE [--out DIR] [--set ...] [--overwrite] [--restart DIR]. SIGTERM and SIGINT stop
// the run at a checkpoint (exit 128 + the signal); the handlers before the run are restored after it.
int run_case(const std::string& case_path, const std::string& out_override, const std::vector<std::string>& sets,
             bool overwrite, const std::string& restart_dir);
// agglo resume DIR [--set ...]
int resume_case(const std::string& dir, const std::vector<std::string>& sets);
// agglo check CASE
int check_case(const std::string& case_path, const std::vector<std::string>& sets);
// agglo shapes [--diameter D]
int print_shapes(double diameter);
// agglo pack CASE [--out FILE]
int pack(const std::string& case_path, const std::string& out, const std::vector<std::string>& sets);
// agglo fragments DIR
int fragments_command(const std::string& dir);
// agglo render DIR [--set ...] [--images DIR] [--movie]
int render_command(const std::string& dir, const std::vector<std::string>& sets, const std::string& images_dir,
                   bool movie);

}  // namespace agglo::commands
