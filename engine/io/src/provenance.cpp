#include "agglo/provenance.hpp"

#include <sys/resource.h>

#include <unistd.h>

#include <chrono>
#include <ctime>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace agglo {

namespace build {
extern const char* const version;
extern const char* const commit;
extern const char* const build_type;
}  // namespace build

namespace {
std::string& command_line_text() {
  static std::string text = "(not recorded)";
  return text;
}

std::string shell_quoted(const std::string& a) {
  if (!a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-+=./:,@%") ==
                        std::string::npos)
    return a;
  std::string out = "'";
  for (char ch : a) out += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return out + "'";
}
}  // namespace

void set_command_line(int argc, const char* const* argv) {
  std::string text;
  for (int k = 0; k < argc; ++k) {
    if (k) text += ' ';
    text += shell_quoted(argv[k]);
  }
  command_line_text() = text;
}

const Provenance& provenance() {
  static Provenance p = [] {
    Provenance q;
    q.version = build::version;
    q.commit = build::commit;
    q.build_type = build::build_type;
    const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
    std::tm utc{};
    gmtime_r(&now, &utc);
    char date[32];
    std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", &utc);
    q.date = date;
    char host[256] = {};
    if (gethostname(host, sizeof host - 1) == 0) q.host = host;
    return q;
  }();
  // the thread count as it is now: --threads sets it after the first call (agglo --version's)
#ifdef _OPENMP
  p.threads = omp_get_max_threads();
#endif
  return p;
}

std::string version_line() {
  const Provenance& p = provenance();
  return "agglo " + p.version + " (commit " + p.commit + ", " + p.build_type + ")";
}

std::uint64_t peak_rss_bytes() {
  rusage usage{};
  if (::getrusage(RUSAGE_SELF, &usage) != 0 || usage.ru_maxrss < 0) return 0;
  return static_cast<std::uint64_t>(usage.ru_maxrss) * 1024u;  // Linux reports kilobytes
}

JsonObject provenance_json() {
  const Provenance& p = provenance();
  JsonObject o;
  o.set("version", p.version)
      .set("commit", p.commit)
      .set("build_type", p.build_type)
      .set("command_line", command_line_text())
      .set("date", p.date)
      .set("host", p.host)
      .set("threads", p.threads);
  return o;
}

std::string provenance_comment() {
  const Provenance& p = provenance();
  return "# written by " + version_line() + "\n# command: " + command_line_text() + "\n# date: " + p.date +
         ", host: " + p.host + ", threads: " + std::to_string(p.threads) + "\n";
}

std::vector<std::pair<std::string, std::string>> provenance_attributes() {
  const Provenance& p = provenance();
  return {{"agglo_version", p.version}, {"agglo_commit", p.commit},   {"build_type", p.build_type},
          {"command_line", command_line_text()}, {"date", p.date}, {"host", p.host},
          {"threads", std::to_string(p.threads)}};
}

}  // namespace agglo
