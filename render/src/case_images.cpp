#include "agglo/case_images.hpp"

#include "agglo/frame_files.hpp"


#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <ostream>
#include <toml++/toml.h>
#include <unordered_map>

#include "agglo/vtu_reader.hpp"

namespace agglo::render {

namespace fs = std::filesystem;

bool ImageSchedule::take(double time, bool last) {
  if (!started_) {
    started_ = true;
    next_ = time + interval_;
    return true;
  }
  if (interval_ <= 0.0 || last) return true;
  // a small tolerance: frame times are multiples of the step, not of the interval
  if (time >= next_ - 1e-9 * interval_) {
    while (next_ <= time + 1e-9 * interval_) next_ += interval_;
    return true;
  }
  return false;
}

std::string frame_caption(const std::string& title, double time, double damage_ratio, std::size_t fragments) {
  char line[160];
  std::snprintf(line, sizeof line, "t = %.3f ms   damage %.1f %%   fragments %zu", time * 1e3, 100.0 * damage_ratio,
                fragments);
  return title.empty() ? std::string(line) : title + "\n" + line;
}

std::vector<int> broken_bonds_per_particle(std::size_t particles, const Bonds& bonds) {
  std::vector<int> broken(particles, 0);
  for (std::size_t k = 0; k < bonds.size(); ++k)
    if (bonds.status[k] != BondStatus::intact) {
      ++broken[bonds.a[k]];
      ++broken[bonds.b[k]];
    }
  return broken;
}

namespace {

std::size_t count_fragments_of(const std::vector<std::int64_t>& labels) {
  std::unordered_map<std::int64_t, std::size_t> n;
  for (auto id : labels) ++n[id];
  std::size_t fragments = 0;
  for (const auto& [id, k] : n) fragments += k >= 2;
  return fragments;
}

std::string image_name(std::size_t frame) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "frame_%06zu.png", frame);
  return buf;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// A frame's state, owned: FrameView only points into it. The render worker's copy of a live
// frame and a frame read back from VTU are both one of these.
struct FrameData {
  std::vector<Vec3> position, velocity;
  std::vector<double> radius;
  std::vector<std::int64_t> fragment_id;
  std::vector<int> broken;
  bool wall = true;
  std::string caption;
};

FrameView view_of(const FrameData& f) {
  FrameView v;
  v.position = f.position;
  v.radius = f.radius;
  v.velocity = f.velocity;
  v.fragment_id = f.fragment_id;
  v.broken_bonds = f.broken;
  v.wall = f.wall;
  v.caption = f.caption;
  return v;
}

}  // namespace

struct RenderSink::Worker {
  ImageOptions options;
  double speed_scale;
  std::mutex mutex;
  std::condition_variable cv;
  struct Job {
    FrameData frame;
    std::string path;
    SceneFrame scene;
  };
  Job job;  // filled by the simulation thread while the worker is idle
  bool has_job = false, stop = false;
  std::exception_ptr error;
  std::size_t images = 0;
  double seconds = 0.0, waited = 0.0;
  std::thread thread;

  Worker(const ImageOptions& o, double speed) : options(o), speed_scale(speed) { thread = std::thread([this] { loop(); }); }
  ~Worker() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      stop = true;
    }
    cv.notify_all();
    if (thread.joinable()) thread.join();
  }

  // created on the worker thread (an OSMesa context belongs to its thread); read by the simulation
  // thread only while the worker is idle
  std::unique_ptr<FrameRenderer> renderer;
  // a restart's fragment colours, given to the renderer when it is made
  std::vector<std::pair<std::int64_t, std::size_t>> restored_colours;

  void loop() {
    Job current;
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mutex);
        cv.wait(lock, [&] { return has_job || stop; });
        if (!has_job) return;
        std::swap(current, job);
      }
      const auto t0 = std::chrono::steady_clock::now();
      try {
        const FrameData& f = current.frame;
        if (!renderer) {
          renderer = std::make_unique<FrameRenderer>(options, current.scene);
          renderer->set_fragment_colours(restored_colours);
        }
        renderer->render_png(view_of(f), current.path);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!error) error = std::current_exception();
      }
      {
        std::lock_guard<std::mutex> lock(mutex);
        seconds += seconds_since(t0);
        ++images;
        has_job = false;
      }
      cv.notify_all();
    }
  }

  // Waits until the worker is idle; rethrows its error.
  std::unique_lock<std::mutex> idle() {
    const auto t0 = std::chrono::steady_clock::now();
    std::unique_lock<std::mutex> lock(mutex);
    cv.wait(lock, [&] { return !has_job; });
    waited += seconds_since(t0);
    if (error) std::rethrow_exception(error);
    return lock;
  }
};

RenderSink::RenderSink(std::string case_dir, CaseImageOptions options, double speed_scale,
                       std::function<const std::vector<std::int64_t>&()> labels)
    : dir_((fs::path(case_dir) / "images").string()),
      options_(std::move(options)),
      speed_scale_(speed_scale),
      labels_(std::move(labels)),
      schedule_(options_.image_interval),
      worker_(std::make_unique<Worker>(options_.image, speed_scale_)) {
  fs::create_directories(dir_);
}

RenderSink::~RenderSink() = default;

void RenderSink::submit(const Simulation& sim, std::size_t frame) {
  auto lock = worker_->idle();
  FrameData& s = worker_->job.frame;
  const Particles& p = sim.particles();
  s.position.assign(p.position.begin(), p.position.end());
  s.velocity.assign(p.velocity.begin(), p.velocity.end());
  s.radius.assign(p.radius.begin(), p.radius.end());
  static const std::vector<std::int64_t> none;
  const std::vector<std::int64_t>& labels = labels_ ? labels_() : none;
  if (labels.size() == p.size())
    s.fragment_id.assign(labels.begin(), labels.end());
  else
    s.fragment_id.clear();
  s.broken = broken_bonds_per_particle(p.size(), sim.bonds());
  s.wall = !sim.walls().empty();
  s.caption = frame_caption(options_.title, sim.time(), sim.damage_ratio(), count_fragments_of(labels));
  if (!has_scene_) {
    scene_ = frame_scene(p.position, p.radius, speed_scale_);
    has_scene_ = true;
  }
  worker_->job.scene = scene_;
  worker_->job.path = (fs::path(dir_) / image_name(frame)).string();
  worker_->has_job = true;
  lock.unlock();
  worker_->cv.notify_all();
}

void RenderSink::on_frame(const Simulation& sim, std::size_t frame) {
  last_frame_ = frame;
  last_rendered_ = schedule_.take(sim.time(), false);
  if (last_rendered_) submit(sim, frame);
}

void RenderSink::finish(const Simulation& sim) {
  // the final frame always gets its image
  if (!last_rendered_) submit(sim, last_frame_);
  worker_->idle();
}

void RenderSink::save_state(StateArchive& archive) {
  const auto lock = worker_->idle();
  archive.put_scalar("render/schedule_next", schedule_.next());
  archive.put_scalar("render/schedule_started", static_cast<std::uint8_t>(schedule_.started() ? 1 : 0));
  archive.put_scalar("render/last_frame", static_cast<std::uint64_t>(last_frame_));
  archive.put_scalar("render/last_rendered", static_cast<std::uint8_t>(last_rendered_ ? 1 : 0));
  archive.put_scalar("render/has_scene", static_cast<std::uint8_t>(has_scene_ ? 1 : 0));
  archive.put_scalar("render/scene_centre", scene_.centre);
  archive.put_scalar("render/scene_size", scene_.size);
  archive.put_scalar("render/scene_speed_scale", scene_.speed_scale);
  archive.put_scalar("render/images", static_cast<std::uint64_t>(worker_->images));
  const auto colours = worker_->renderer ? worker_->renderer->fragment_colours() : worker_->restored_colours;
  std::vector<std::int64_t> id;
  std::vector<std::uint64_t> entry;
  for (const auto& [i, e] : colours) {
    id.push_back(i);
    entry.push_back(e);
  }
  archive.put("render/fragment_colour_id", id);
  archive.put("render/fragment_colour_entry", entry);
}

void RenderSink::restore_state(const StateArchive& archive, const std::string& from_dir, std::size_t frames) {
  if (!archive.has("render/schedule_next"))
    throw InputError("checkpoint: the run it continues rendered no images (output.render was off)");
  schedule_.restore(archive.scalar<double>("render/schedule_next"), archive.scalar<std::uint8_t>("render/schedule_started") != 0);
  last_frame_ = static_cast<std::size_t>(archive.scalar<std::uint64_t>("render/last_frame"));
  last_rendered_ = archive.scalar<std::uint8_t>("render/last_rendered") != 0;
  has_scene_ = archive.scalar<std::uint8_t>("render/has_scene") != 0;
  scene_.centre = archive.vec3("render/scene_centre");
  scene_.size = archive.scalar<double>("render/scene_size");
  scene_.speed_scale = archive.scalar<double>("render/scene_speed_scale");
  {
    const auto lock = worker_->idle();
    worker_->images = static_cast<std::size_t>(archive.scalar<std::uint64_t>("render/images"));
    std::vector<std::int64_t> id;
    std::vector<std::uint64_t> entry;
    archive.get("render/fragment_colour_id", id);
    archive.get("render/fragment_colour_entry", entry);
    if (id.size() != entry.size()) throw InputError("checkpoint: the fragment colours disagree in length");
    worker_->restored_colours.clear();
    for (std::size_t k = 0; k < id.size(); ++k) worker_->restored_colours.emplace_back(id[k], static_cast<std::size_t>(entry[k]));
    if (worker_->renderer) worker_->renderer->set_fragment_colours(worker_->restored_colours);
  }
  adopt_frame_files((fs::path(from_dir) / "images").string(), dir_, ".", "frame_", ".png", frames);
}

std::size_t RenderSink::images() const {
  std::lock_guard<std::mutex> lock(worker_->mutex);
  return worker_->images;
}
double RenderSink::seconds() const {
  std::lock_guard<std::mutex> lock(worker_->mutex);
  return worker_->seconds;
}
double RenderSink::wait_seconds() const {
  std::lock_guard<std::mutex> lock(worker_->mutex);
  return worker_->waited;
}

namespace {

// The caption is made here: the damage ratio is known only from the bonds file.
FrameData read_saved_frame(const std::string& particles_file, const std::string& bonds_file, const std::string& title,
                           double time) {
  const VtuFrame pf = read_vtu(particles_file);
  FrameData f;
  const std::vector<double> x = pf.points_array.as_double();
  f.radius = pf.point_data.at("radius").as_double();
  const auto v = pf.point_data.find("velocity");
  const std::vector<double> vel = v != pf.point_data.end() ? v->second.as_double() : std::vector<double>{};
  for (std::size_t i = 0; i < pf.points; ++i) {
    f.position.emplace_back(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
    if (vel.size() == 3 * pf.points) f.velocity.emplace_back(vel[3 * i], vel[3 * i + 1], vel[3 * i + 2]);
  }
  if (const auto id = pf.point_data.find("fragment_id"); id != pf.point_data.end()) f.fragment_id = id->second.as_int();
  f.broken.assign(pf.points, 0);
  std::size_t bonds = 0, bonds_broken = 0;
  if (!bonds_file.empty()) {
    const VtuFrame bf = read_vtu(bonds_file);
    const std::vector<std::int64_t> conn = bf.connectivity.as_int();
    const std::vector<std::int64_t> intact = bf.cell_data.at("intact").as_int();
    bonds = bf.cells;
    for (std::size_t k = 0; k < bf.cells; ++k)
      if (!intact[k]) {
        ++bonds_broken;
        ++f.broken[static_cast<std::size_t>(conn[2 * k])];
        ++f.broken[static_cast<std::size_t>(conn[2 * k + 1])];
      }
  }
  f.caption = frame_caption(title, time, bonds ? static_cast<double>(bonds_broken) / static_cast<double>(bonds) : 0.0,
                            count_fragments_of(f.fragment_id));
  return f;
}

struct CaseFrames {
  std::vector<std::pair<double, std::string>> particles, bonds;
};

CaseFrames case_frames(const std::string& case_dir) {
  CaseFrames c;
  c.particles = read_pvd((fs::path(case_dir) / "particles.pvd").string());
  if (fs::exists(fs::path(case_dir) / "bonds.pvd")) c.bonds = read_pvd((fs::path(case_dir) / "bonds.pvd").string());
  if (c.particles.empty()) throw InputError(case_dir + "/particles.pvd: lists no frames");
  if (!c.bonds.empty() && c.bonds.size() != c.particles.size())
    throw InputError(case_dir + ": particles.pvd lists " + std::to_string(c.particles.size()) + " frames, bonds.pvd " +
                     std::to_string(c.bonds.size()));
  return c;
}

}  // namespace

std::string case_title(const std::string& shape, const std::string& mode, double velocity) {
  char v[32];
  std::snprintf(v, sizeof v, "%g m/s", velocity);
  // a sphere has one mode, a particle file its own orientation
  return shape + (shape == "sphere" || shape == "particles" ? std::string() : " · " + mode) + " · " + v;
}

CaseLabel case_label(const std::string& case_dir) {
  CaseLabel l;
  const fs::path file = fs::path(case_dir) / "case.resolved.toml";
  if (!fs::exists(file)) return l;
  try {
    const toml::table t = toml::parse_file(file.string());
    const std::string shape = t["specimen"]["shape"].value_or(std::string());
    const std::string mode = t["impact"]["mode"].value_or(std::string());
    l.velocity = t["impact"]["velocity"].value_or(0.0);
    l.title = case_title(shape, mode, l.velocity);
  } catch (const toml::parse_error&) {
    // an unreadable resolved config only costs the caption
  }
  return l;
}

RenderedCase render_case_frames(const std::string& case_dir, const CaseImageOptions& options,
                                const std::string& images_dir, std::ostream& log) {
  const CaseFrames frames = case_frames(case_dir);
  const std::string dir = images_dir.empty() ? (fs::path(case_dir) / "images").string() : images_dir;
  fs::create_directories(dir);
  CaseImageOptions o = options;
  const CaseLabel label = case_label(case_dir);
  if (o.title.empty()) o.title = label.title;
  std::unique_ptr<FrameRenderer> renderer;
  ImageSchedule schedule(o.image_interval);
  RenderedCase out;
  for (std::size_t k = 0; k < frames.particles.size(); ++k) {
    const bool last = k + 1 == frames.particles.size();
    if (!schedule.take(frames.particles[k].first, last)) continue;
    const FrameData f = read_saved_frame((fs::path(case_dir) / frames.particles[k].second).string(),
                                         frames.bonds.empty() ? std::string() : (fs::path(case_dir) / frames.bonds[k].second).string(),
                                         o.title, frames.particles[k].first);
    const auto t0 = std::chrono::steady_clock::now();
    if (!renderer) {
      double speed = label.velocity;
      for (const auto& v : f.velocity) speed = std::max(speed, v.norm());
      renderer = std::make_unique<FrameRenderer>(o.image, frame_scene(f.position, f.radius, speed));
    }
    renderer->render_png(view_of(f), (fs::path(dir) / image_name(k)).string());
    out.seconds += seconds_since(t0);
    ++out.images;
  }
  log << "agglo: " << out.images << " images in " << dir << " (" << out.seconds << " s rendering)\n";
  return out;
}

Image render_last_frame(const std::string& case_dir, const CaseImageOptions& options) {
  const CaseFrames frames = case_frames(case_dir);
  const FrameData first = read_saved_frame((fs::path(case_dir) / frames.particles.front().second).string(), std::string(),
                                           std::string(), frames.particles.front().first);
  const std::size_t k = frames.particles.size() - 1;
  const FrameData last = read_saved_frame((fs::path(case_dir) / frames.particles[k].second).string(),
                                          frames.bonds.empty() ? std::string() : (fs::path(case_dir) / frames.bonds[k].second).string(),
                                          options.title, frames.particles[k].first);
  double speed = case_label(case_dir).velocity;
  for (const auto& v : first.velocity) speed = std::max(speed, v.norm());
  // framed on the first frame, as the case's own sequence is
  FrameRenderer renderer(options.image, frame_scene(first.position, first.radius, speed));
  return renderer.render(view_of(last));
}

}  // namespace agglo::render
