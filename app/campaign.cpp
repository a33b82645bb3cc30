#include "campaign.hpp"

#include <algorithm>
#include <chrono>
#include <exception>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <sstream>
#include <thread>
#include <vector>

#include "agglo/csv_units.hpp"
#include "agglo/case_config.hpp"
#include "agglo/checkpoint_h5.hpp"
#include "agglo/impact_case.hpp"
#include "agglo/json.hpp"
#include "agglo/provenance.hpp"
#include "process.hpp"
#include "agglo/summary_file.hpp"
#include "campaign_report.hpp"
#include "campaign_setting.hpp"
#include "distribution.hpp"
#include "figures.hpp"
#include "output_folder.hpp"

namespace agglo {

namespace fs = std::filesystem;

int thread_budget() {
  if (const char* env = std::getenv("OMP_NUM_THREADS")) {
    const int n = std::atoi(env);
    if (n > 0) return n;
  }
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

JobQueue::JobQueue(const std::vector<Job>& jobs) : jobs_(jobs), started_(jobs.size(), 0), finished_(jobs.size(), 0) {}

long JobQueue::take() {
  while (first_ < started_.size() && started_[first_]) ++first_;
  for (std::size_t i = first_; i < started_.size(); ++i) {
    if (started_[i]) continue;
    const long after = jobs_[i].after;
    if (after >= 0 && !finished_[static_cast<std::size_t>(after)]) continue;
    started_[i] = 1;
    return static_cast<long>(i);
  }
  return -1;
}

void JobQueue::finish(std::size_t job) { finished_[job] = 1; }

// Runs the jobs, `slots` at a time, each child with OMP_NUM_THREADS=threads; no shell.
// Returns the exit code of each job.
void report_job_end(const char* who, const std::string& name, int code, int rank, double took, double elapsed,
                    std::size_t done, std::size_t total) {
  const double eta = elapsed / static_cast<double>(done) * static_cast<double>(total - done);
  const std::string on = rank >= 0 ? " on rank " + std::to_string(rank) : std::string();
  std::fprintf(stderr, "%s: %s %s%s in %.1f s (%zu/%zu, ETA %.0f s)\n", who, name.c_str(), code == 0 ? "done" : "FAILED",
               on.c_str(), took, done, total, eta);
}

std::vector<int> run_jobs(const std::string& exe, const std::vector<Job>& jobs, int slots, int threads, const char* who) {
  std::vector<int> codes(jobs.size(), -1);
  std::map<pid_t, std::size_t> running;
  using clock = std::chrono::steady_clock;
  const auto batch_start = clock::now();
  std::vector<clock::time_point> started(jobs.size());
  // (never a rank's MPI variables: a child agglo would take itself for a rank)
  const std::vector<std::string> env =
      environment_without(environment_with("OMP_NUM_THREADS", std::to_string(threads)), mpi_environment_prefixes());
  JobQueue queue(jobs);
  std::size_t done = 0;
  while (done < jobs.size()) {
    while (static_cast<int>(running.size()) < slots) {
      const long next = queue.take();
      if (next < 0) break;
      const auto k = static_cast<std::size_t>(next);
      const Job& j = jobs[k];
      std::vector<std::string> argv = {exe};
      argv.insert(argv.end(), j.args.begin(), j.args.end());
      const pid_t pid = start_process(argv, j.log, &env);
      if (pid < 0) {
        codes[k] = 127;  // the shell's code for a program it could not run
        queue.finish(k);
        ++done;
      } else {
        running[pid] = k;
        started[k] = clock::now();
        std::fprintf(stderr, "%s: started %s\n", who, j.name.c_str());
      }
    }
    // every job has ended, or (cannot happen: a job's `after` comes before it) none can start
    if (running.empty()) break;
    const ChildExit exited = wait_any_process();
    if (exited.pid <= 0) {  // no child left to wait for: the running ones' results are lost
      for (const auto& [pid, index] : running) {
        codes[index] = -1;
        queue.finish(index);
        std::fprintf(stderr, "%s: %s FAILED (could not be waited for)\n", who, jobs[index].name.c_str());
      }
      done += running.size();
      running.clear();
      continue;
    }
    auto it = running.find(exited.pid);
    if (it == running.end()) continue;
    codes[it->second] = exited.code;
    queue.finish(it->second);
    report_job_end(who, jobs[it->second].name, codes[it->second], -1,
                   std::chrono::duration<double>(clock::now() - started[it->second]).count(),
                   std::chrono::duration<double>(clock::now() - batch_start).count(), done + 1, jobs.size());
    running.erase(it);
    ++done;
  }
  return codes;
}

namespace {

// A replicate's turn about the wall normal ([campaign] spin), uniform in [0, 360) degrees from its
// seed (SplitMix64: the same angle on every machine).
double spin_angle(std::int64_t seed) {
  std::uint64_t z = static_cast<std::uint64_t>(seed) + 0x9e3779b97f4a7c15ULL + 0x7370696eULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return 360.0 * static_cast<double>(z >> 11) * 0x1.0p-53;
}

// Completed with the config it would have now: a case completed before the campaign's [set] or
// base case changed is stale, and is run again (the hash is of the resolved config, see
// config_hash).
bool completed_as(const fs::path& case_dir, const std::string& hash, const std::string& name, bool say) {
  const SummaryFile s = read_summary_file(case_dir / "summary.json");
  if (!s.completed()) return false;
  const std::string& was = s.config_hash;
  if (was == hash) return true;
  if (say) std::fprintf(stderr, "campaign: %s was completed with another config (hash %s, now %s): run again\n", name.c_str(),
               was.empty() ? "none" : was.c_str(), hash.c_str());
  return false;
}

// The newest checkpoint of a killed case when it continues the config the case runs now (its
// config hash) on this build; "" otherwise (the case then runs again from the start).
std::string resumable_checkpoint(const fs::path& case_dir, const std::string& hash) {
  const std::string path = latest_checkpoint(case_dir.string());
  if (path.empty()) return path;
  try {
    auto a = read_checkpoint_attributes(path);
    if (a["config_hash"] == hash && written_by_this_build(a) && fs::is_regular_file(case_dir / "case.resolved.toml"))
      return path;
  } catch (const std::exception&) {
  }
  return "";
}

// The shards of a campaign: each group of cases that share a packing goes whole to one shard
// (so no two shards pack the same cache file), the groups largest first to the shard with the
// least work so far (longest processing time first; ties to the lower shard, then by name: the
// same split on every machine). Returns each group's shard, 0-based.
std::map<std::string, int> assign_shards(const std::map<std::string, double>& group_cost, int shards) {
  std::vector<std::pair<std::string, double>> groups(group_cost.begin(), group_cost.end());
  std::stable_sort(groups.begin(), groups.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  std::vector<double> load(static_cast<std::size_t>(shards), 0.0);
  std::map<std::string, int> shard_of;
  for (const auto& [key, cost] : groups) {
    const auto least = std::min_element(load.begin(), load.end());
    *least += cost;
    shard_of[key] = static_cast<int>(least - load.begin());
  }
  return shard_of;
}

}  // namespace

std::pair<int, int> parse_shard(const std::string& text, const std::string& option) {
  const auto slash = text.find('/');
  auto whole = [](const std::string& t, int* v) {
    if (t.empty() || t.size() > 6 || t.find_first_not_of("0123456789") != std::string::npos) return false;
    *v = std::stoi(t);
    return true;
  };
  int i = 0, n = 0;
  if (slash == std::string::npos || !whole(text.substr(0, slash), &i) || !whole(text.substr(slash + 1), &n) || n < 1 ||
      i < 1 || i > n)
    throw InputError(option + " " + text + ": expected I/N with 1 <= I <= N (the I-th of N shards: --shard 2/4)");
  return {i, n};
}

int run_campaign(const std::string& campaign_path, const std::string& self_exe, const CampaignOptions& options) {
  CampaignConfig c = read_campaign_config(campaign_path);
  if (!options.out.empty()) c.out = options.out;
  c.set.insert(c.set.end(), options.sets.begin(), options.sets.end());  // later keys win in agglo run
  if (options.jobs > 0) c.parallel = options.jobs;
  const fs::path out = c.out;
  const bool sharded = options.shard_count > 0;
  if (sharded)  // the options may come from elsewhere than the command line: the same rule, the same message
    parse_shard(std::to_string(options.shard_index) + "/" + std::to_string(options.shard_count));
  const std::string shard_name =
      sharded ? "shard_" + std::to_string(options.shard_index) + "_of_" + std::to_string(options.shard_count) : "";
  // under mpirun, rank 0 owns the folder and the report; every rank runs cases
  Distribution* const ranks = distribution();
  const bool leader = ranks == nullptr || ranks->rank() == 0;
  // one campaign at a time in a folder, or its shards side by side (each shard once); it resumes
  // what an earlier one left
  std::unique_ptr<OutputFolder> folder, shard_folder;
  std::exception_ptr setup_error;
  if (leader) try {
      folder = std::make_unique<OutputFolder>(out.string(), std::vector<std::string>{}, false, "[campaign] out", sharded);
      if (sharded) shard_folder = std::make_unique<OutputFolder>((out / "shards" / shard_name).string(),
                                                                 std::vector<std::string>{}, false, "--shard");
      fs::create_directories(out / "cases");
      fs::create_directories(out / "cache");
      fs::create_directories(out / "logs");
    } catch (...) {
      setup_error = std::current_exception();
    }
  if (ranks && !ranks->all(setup_error == nullptr) && !setup_error)
    throw InputError("campaign " + out.string() + ": rank 0 could not take the campaign's folder (its message says why)");
  if (setup_error) std::rethrow_exception(setup_error);
  // the whole thread budget, never more: cases side by side, each with its share; a rank runs one
  // case at a time, with the threads of its share of its machine
  const int budget = ranks ? std::max(1, thread_budget() / (std::getenv("OMP_NUM_THREADS") ? 1 : ranks->local_size()))
                           : thread_budget();
  int slots = ranks ? 1 : c.parallel > 0 ? static_cast<int>(c.parallel) : budget;
  if (slots > budget) {
    std::fprintf(stderr, "campaign: %d cases at once would exceed the thread budget of %d (OMP_NUM_THREADS); running %d\n",
                 slots, budget, budget);
    slots = budget;
  }
  const int threads = std::max(1, budget / slots);
  if (ranks && leader)
    std::fprintf(stderr, "campaign: %d MPI ranks (%d on this machine), each one case at a time with %d thread%s\n",
                 ranks->size(), ranks->local_size(), threads, threads == 1 ? "" : "s");
  else if (!ranks)
    std::fprintf(stderr, "campaign: %d cases at once, %d thread%s each (budget %d)\n", slots, threads,
                 threads == 1 ? "" : "s", budget);
  auto run_all = [&](const std::vector<Job>& jobs) {
    return ranks ? ranks->run_jobs(self_exe, jobs, threads, "campaign") : run_jobs(self_exe, jobs, slots, threads);
  };

  // the base case as every case starts from it: the sizes a resolution scales, the spin it replaces
  const CaseConfig base = read_case_config(c.base, c.set);
  if (c.spin && (base.impact.rotation_angle != 0.0 || base.impact.rotation_axis != std::array<double, 3>{0.0, 0.0, 1.0}))
    throw InputError(c.source + ": [campaign] spin turns each replicate about the wall normal by its own angle, "
                     "replacing the base case's impact.rotation_angle; leave that at 0 (rotation_axis [0, 0, 1])");
  const std::vector<double> angles = c.angles.empty() ? std::vector<double>{base.impact.angle} : c.angles;
  const std::vector<double> sizes = c.sizes.empty() ? std::vector<double>{0.0} : c.sizes;
  if (!c.sizes.empty())
    for (const auto& [key, value] : c.set)
      if (key == "specimen.equivalent_diameter")
        throw InputError(c.source + ": [campaign] sizes sets each case's specimen.equivalent_diameter; remove it from [set] "
                         "(it is " + value + " there)");

  struct Case {
    std::string name, shape, mode;
    CampaignSetting setting;
    std::int64_t seed;
  };
  std::vector<Case> cases;
  for (const auto& shape : c.shapes)
    for (const auto& mode : c.modes) {
      if (shape == "sphere" && mode != "face") continue;  // a sphere has one mode
      for (double v : c.velocities)
        for (double angle : angles)
          for (double resolution : c.resolutions)
            for (double size : sizes)
              for (std::int64_t seed : c.seeds) {
                const CampaignSetting setting{v, angle, resolution, size};
                std::ostringstream name;
                name << shape << "_" << mode << "_" << setting.tag() << "_s" << seed;
                cases.push_back({name.str(), shape, mode, setting, seed});
              }
    }
  // one packing per (shape, resolution, size, seed), shared by the modes, velocities and angles
  auto pack_key = [&](const Case& k) {
    std::string key = k.shape;
    if (k.setting.resolution != 1.0) key += "_r" + format_double(k.setting.resolution);
    return key + k.setting.size_tag() + "_s" + std::to_string(k.seed);
  };
  auto cache_of = [&](const Case& k) { return (out / "cache" / (pack_key(k) + ".h5")).string(); };
  // what a case costs, relative to the others, in particle-steps: particles go as (D f / R)^3 and
  // steps as f / R (the time step follows the radii), D the lump's size, f the resolution
  auto relative_cost = [&](const Case& k) {
    const double d = k.setting.size != 0.0 ? k.setting.size : base.specimen.equivalent_diameter;
    const double f = k.setting.resolution;
    return d * d * d * f * f * f * f;
  };
  // the cases of this shard (all of them without --shard)
  std::vector<bool> mine(cases.size(), true);
  if (sharded) {
    std::map<std::string, double> group_cost;
    for (const auto& k : cases) group_cost[pack_key(k)] += relative_cost(k);
    const std::map<std::string, int> shard_of = assign_shards(group_cost, options.shard_count);
    std::size_t count = 0;
    for (std::size_t i = 0; i < cases.size(); ++i) {
      mine[i] = shard_of.at(pack_key(cases[i])) == options.shard_index - 1;
      count += mine[i];
    }
    if (leader)
      std::fprintf(stderr, "campaign: shard %d of %d: %zu of %zu cases (%zu packings)\n", options.shard_index,
                   options.shard_count, count, cases.size(), group_cost.size());
  }
  // the overrides of a case's packing, and of its run
  using Sets = std::vector<std::pair<std::string, std::string>>;
  auto pack_sets = [&](const Case& k) {
    Sets s = c.set;
    s.insert(s.end(), {{"specimen.shape", k.shape},
                       {"specimen.seed", std::to_string(k.seed)},
                       {"specimen.cache", cache_of(k)}});
    // a finer resolution: the same specimen of smaller spheres, the installation gap scaled with them
    // (a relative gap, installation_gap_ratio, scales by itself)
    if (const double f = k.setting.resolution; f != 1.0)
      s.insert(s.end(), {{"specimen.radius_min", format_double(base.specimen.radius_min / f)},
                         {"specimen.radius_max", format_double(base.specimen.radius_max / f)},
                         {"material.bond.installation_gap", format_double(base.material.bond.installation_gap / f)}});
    if (k.setting.size != 0.0) s.emplace_back("specimen.equivalent_diameter", format_double(k.setting.size));
    return s;
  };
  auto run_sets = [&](const Case& k) {
    Sets s = pack_sets(k);
    s.insert(s.end(), {{"impact.mode", k.mode}, {"impact.velocity", format_double(k.setting.velocity)}});
    if (!c.angles.empty()) s.emplace_back("impact.angle", format_double(k.setting.angle));
    // the replicate's own turn about the wall normal: the mode is kept, the packing meets the wall
    // at another azimuth (the same for the modes of one packing, so their differences stay paired)
    if (c.spin) s.emplace_back("impact.rotation_angle", format_double(spin_angle(k.seed)));
    return s;
  };
  auto as_args = [](const Sets& sets) {
    std::vector<std::string> a;
    for (const auto& [key, value] : sets) a.insert(a.end(), {"--set", key + "=" + value});
    return a;
  };

  // what each case's summary must record to count as done: the hash of the config it runs
  // (resolved once per case: a campaign of thousands of cases reads its base config that often)
  std::vector<bool> done(cases.size());
  std::vector<std::string> hash(cases.size());
  for (std::size_t i = 0; i < cases.size(); ++i) {
    if (!mine[i]) continue;
    hash[i] = config_hash(read_case_config(c.base, run_sets(cases[i])));
    done[i] = completed_as(out / "cases" / cases[i].name, hash[i], cases[i].name, leader);
  }

  // 1. pack each (shape, seed) once; a case reuses the cached agglomerate, and starts once its
  // packing has ended (largest first: case costs differ a hundredfold, and the last to start sets
  // the wall time)
  std::vector<std::pair<double, Job>> packs;
  std::map<std::string, bool> queued;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const Case& k = cases[i];
    if (done[i] || !mine[i]) continue;
    const std::string key = pack_key(k);
    if (queued[key]) continue;
    queued[key] = true;
    Job j{"pack " + key, {"pack", c.base}, (out / "logs" / ("pack_" + key + ".log")).string()};
    const auto extra = as_args(pack_sets(k));
    j.args.insert(j.args.end(), extra.begin(), extra.end());
    packs.emplace_back(relative_cost(k), j);
  }
  auto largest_first = [](std::vector<std::pair<double, Job>>& jobs) {
    std::stable_sort(jobs.begin(), jobs.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    std::vector<Job> sorted;
    for (auto& j : jobs) sorted.push_back(std::move(j.second));
    return sorted;
  };
  std::vector<Job> jobs = largest_first(packs);
  std::map<std::string, long> pack_job;  // the packing's job, by its name ("pack " + key)
  for (std::size_t i = 0; i < jobs.size(); ++i) pack_job[jobs[i].name] = static_cast<long>(i);
  auto after_packing = [&](const Case& k, Job j) {
    const auto it = pack_job.find("pack " + pack_key(k));
    j.after = it == pack_job.end() ? -1 : it->second;
    return j;
  };

  // 2. the impacts, skipping completed cases
  std::vector<std::pair<double, Job>> runs;
  std::size_t skipped = 0;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const Case& k = cases[i];
    const fs::path dir = out / "cases" / k.name;
    if (!mine[i]) continue;
    if (done[i]) {
      ++skipped;
      continue;
    }
    const std::string log = (out / "logs" / (k.name + ".log")).string();
    // a killed case goes on from its checkpoint (bit-identical to an uninterrupted run)
    if (!resumable_checkpoint(dir, hash[i]).empty()) {
      if (leader) std::fprintf(stderr, "campaign: %s was stopped: resumed from its checkpoint\n", k.name.c_str());
      runs.emplace_back(relative_cost(k), after_packing(k, Job{k.name, {"resume", dir.string()}, log}));
      continue;
    }
    // the campaign owns its case folders: what a killed or stale run left is cleared first
    Job j{k.name, {"run", c.base, "--out", dir.string(), "--overwrite"}, log};
    const auto extra = as_args(run_sets(k));
    j.args.insert(j.args.end(), extra.begin(), extra.end());
    runs.emplace_back(relative_cost(k), after_packing(k, j));
  }
  if (skipped && leader) std::fprintf(stderr, "campaign: %zu cases already completed, not run again\n", skipped);
  for (auto& j : largest_first(runs)) jobs.push_back(std::move(j));
  int failures = 0;
  for (int code : run_all(jobs)) failures += code != 0;
  // the other ranks are done: rank 0 has every case's exit code, and writes what follows
  if (!leader) return 0;

  if (sharded) {
    // a shard writes no report (it has a part of the cases): what it ran, beside its lock
    std::vector<std::string> names;
    for (std::size_t i = 0; i < cases.size(); ++i)
      if (mine[i]) names.push_back(cases[i].name);
    write_file_atomically((out / "shards" / shard_name / "shard.json").string(),
                          JsonObject()
                              .set("campaign", fs::absolute(campaign_path).string())
                              .set("shard", options.shard_index)
                              .set("shards", options.shard_count)
                              .set("cases", names)
                              .set("failed", failures)
                              .set("provenance", provenance_json())
                              .str() +
                              "\n");
    std::fprintf(stderr,
                 "campaign: shard %d of %d: %zu cases, %d failed. Once every shard is done, `agglo campaign %s` "
                 "without --shard finds them completed and writes the report\n",
                 options.shard_index, options.shard_count, names.size(), failures, campaign_path.c_str());
    return failures == 0 ? 0 : 4;
  }

  // 3. campaign.csv from the summaries
  const std::vector<std::string> fields = {
      "shape", "mode", "velocity", "sphericity", "particles", "bonds_initial", "bonds_broken", "bonds_broken_tensile",
      "bonds_broken_shear", "damage_ratio", "max_wall_force", "time_of_max_wall_force", "fragment_count",
      "debris_count", "largest_fragment_mass_fraction", "d50", "t10", "mean_coordination", "steps", "time_step",
      "wall_clock_seconds", "loop_seconds", "angle", "max_wall_force_tangential", "impacts_done",
      "cumulative_damage_ratio", "final_largest_fragment_of_original"};
  std::ostringstream csv;
  csv << "case,seed,status";
  for (const auto& f : fields) csv << "," << f;
  csv << ",resolution" << (c.sizes.empty() ? "" : ",size") << "\n";
  for (const auto& k : cases) {
    const SummaryFile s = read_summary_file(out / "cases" / k.name / "summary.json");
    const std::string status = !s.found ? "missing" : s.status;
    csv << k.name << "," << k.seed << "," << status;
    for (const auto& f : fields) csv << "," << s.field(f);
    csv << "," << format_double(k.setting.resolution);
    if (!c.sizes.empty()) csv << "," << format_double(k.setting.size);
    csv << "\n";
  }
  write_csv_with_units((out / "campaign.csv").string(), csv.str());
  // 3b. the ensembles: conditions.csv, comparisons.csv, correlations.csv, breakage_parameters.json
  // and study.md
  BreakageFitPoints breakage;
  {
    std::vector<CampaignRun> report;
    for (const auto& k : cases) {
      const SummaryFile s = read_summary_file(out / "cases" / k.name / "summary.json");
      report.push_back(campaign_run(k.shape, k.mode, k.setting, k.seed, s, out / "cases" / k.name));
    }
    breakage = write_campaign_report(out, report, c, campaign_path);
  }
  // provenance beside the table, not in its rows: two campaigns' tables compare line by line
  write_file_atomically((out / "campaign.json").string(), JsonObject()
                                                              .set("campaign", fs::absolute(campaign_path).string())
                                                              .set("cases", static_cast<std::uint64_t>(cases.size()))
                                                              .set("failed", failures)
                                                              .set("provenance", provenance_json())
                                                              .str() +
                                                              "\n");

  // 4. the study's figures, from the completed cases
  std::vector<CampaignCase> records;
  for (const auto& k : cases) {
    CampaignCase r;
    r.name = k.name;
    r.shape = k.shape;
    r.mode = k.mode;
    r.setting = k.setting;
    r.seed = k.seed;
    r.dir = (out / "cases" / k.name).string();
    const SummaryFile s = read_summary_file(out / "cases" / k.name / "summary.json");
    r.completed = s.completed();
    if (r.completed) {
      r.sphericity = s.number("sphericity");
      r.max_wall_force = s.number("max_wall_force");
      r.damage_ratio = s.number("damage_ratio");
      r.original_diameter = s.number("original_diameter");
    }
    records.push_back(r);
  }
  try {
    write_campaign_figures(out.string(), records, c.shapes, c.modes, std::cerr);
    if (!breakage.ecs.empty()) write_jk_figure(out.string(), breakage.ecs, breakage.t10, breakage.label, breakage.jk);
    if (!breakage.trials.empty()) write_vp_figure(out.string(), breakage.trials, breakage.trial_group, breakage.vp);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "campaign: figures failed: %s\n", e.what());
    ++failures;
  }
  std::fprintf(stderr, "campaign: %zu cases, %d failed; wrote %s\n", cases.size(), failures,
               (out / "campaign.csv").string().c_str());
  return failures == 0 ? 0 : 4;
}

}  // namespace agglo
