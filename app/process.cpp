#include "process.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdlib>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace agglo {

namespace {

// posix_spawn takes char* const[]; it does not write through them.
std::vector<char*> c_strings(const std::vector<std::string>& strings) {
  std::vector<char*> out;
  for (const auto& s : strings) out.push_back(const_cast<char*>(s.c_str()));
  out.push_back(nullptr);
  return out;
}

int exit_code(int wait_status) { return WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : 128; }

}  // namespace

std::vector<std::string> environment_with(const std::string& name, const std::string& value) {
  const std::string prefix = name + "=";
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e)
    if (std::string(*e).rfind(prefix, 0) != 0) env.emplace_back(*e);
  env.push_back(prefix + value);
  return env;
}

std::vector<std::string> environment_without(std::vector<std::string> env, const std::vector<std::string>& prefixes) {
  std::erase_if(env, [&](const std::string& e) {
    for (const auto& p : prefixes)
      if (e.rfind(p, 0) == 0) return true;
    return false;
  });
  return env;
}

const std::vector<std::string>& mpi_environment_prefixes() {
  static const std::vector<std::string> prefixes = {"OMPI_", "PMIX_", "PMI_", "HYDRA_", "MPI_LOCAL", "OPAL_"};
  return prefixes;
}

int mpirun_ranks() {
  for (const char* size : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "MPI_LOCALNRANKS"})
    if (const char* v = std::getenv(size)) return std::max(1, std::atoi(v));
  for (const char* rank : {"PMIX_RANK", "PMI_RANK"})
    if (std::getenv(rank)) return 1;
  return 0;
}

pid_t start_process(const std::vector<std::string>& argv, const std::string& log, const std::vector<std::string>* env) {
  const std::vector<char*> args = c_strings(argv);
  const std::vector<char*> envp = env ? c_strings(*env) : std::vector<char*>{};
  posix_spawn_file_actions_t actions;
  if (!log.empty()) {
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  }
  pid_t pid = 0;
  const int err = posix_spawn(&pid, argv.front().c_str(), log.empty() ? nullptr : &actions, nullptr, args.data(),
                              env ? envp.data() : environ);
  if (!log.empty()) posix_spawn_file_actions_destroy(&actions);
  return err == 0 ? pid : -1;
}

int wait_process(pid_t pid) {
  int status = 0;
  pid_t got;
  do got = waitpid(pid, &status, 0);
  while (got < 0 && errno == EINTR);  // a signal handler ran: the child is still there
  return got < 0 ? -1 : exit_code(status);  // no such child: its result is unknown, not success
}

ChildExit wait_any_process() {
  int status = 0;
  ChildExit e;
  do e.pid = waitpid(-1, &status, 0);
  while (e.pid < 0 && errno == EINTR);
  e.code = e.pid > 0 ? exit_code(status) : -1;
  return e;
}

ChildExit poll_process(pid_t pid) {
  int status = 0;
  ChildExit e;
  do e.pid = waitpid(pid, &status, WNOHANG);
  while (e.pid < 0 && errno == EINTR);
  e.code = e.pid > 0 ? exit_code(status) : (e.pid == 0 ? 0 : -1);
  return e;
}

int run_process(const std::vector<std::string>& argv, const std::string& log, const std::vector<std::string>* env) {
  const pid_t pid = start_process(argv, log, env);
  return pid < 0 ? -1 : wait_process(pid);
}

}  // namespace agglo
