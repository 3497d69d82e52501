#include "daemon.hpp"

#include <sys/eventfd.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstring>
#include <sstream>

#include "imufuse/drivers/monotonic_clock.hpp"
#include "log.hpp"
#include "signal_watch.hpp"
#include "thread_policy.hpp"

namespace imufuse::daemon {

namespace asio = boost::asio;
using Clock = std::chrono::steady_clock;

namespace {

// Housekeeping (the watchdog, the rate, STATUS=, the mirror) runs as often as
// its fastest duty needs: the mirror, a quarter of the watchdog interval, or
// 10 Hz. It rides on the samples' wake-ups (drain()); its timer only stands
// by, this often, and takes over when no samples come.
constexpr auto kMaxTick = std::chrono::milliseconds(100);
constexpr auto kStandbyTick = std::chrono::seconds(1);

// The bandwidth a tuning gives with every sensor in (what status reports
// when the user fixed Q instead).
double nominal_bandwidth(const fusion::FilterTuning& t, const fusion::PipelineConfig& p, int first_channel) {
  if (t.by == fusion::FilterTuning::By::Bandwidth) return t.value;
  if (t.by == fusion::FilterTuning::By::None) return 0;
  double info = 0;
  for (int i = 0; i < p.n_sensors; ++i) {
    const double nd = p.noise_density[i][first_channel];
    info += 1 / (nd * nd * p.rate_hz);
  }
  return fusion::process_noise_to_bandwidth(t.value, 1 / info, p.rate_hz);
}

}  // namespace

Daemon::Daemon(config::DaemonConfig config, DaemonOptions options)
    : config_(std::move(config)), options_(std::move(options)), event_(io_), signals_(io_), tick_(io_) {
  if (options_.socket_path) config_.socket.path = *options_.socket_path;
  if (options_.mirror_path) {
    config_.mirror.path = *options_.mirror_path;
    config_.mirror.enabled = true;
  }
  if (options_.rate_hz) config_.rate_hz = *options_.rate_hz;

  pipeline_config_ = config::to_pipeline_config(config_);
  const fusion::PipelineConfig& pc = pipeline_config_;
  if (auto e = pipeline_.configure(pc); e != fusion::PipelineError::None)
    throw config::ConfigError(config_.source + ": fusion: " + fusion::pipeline_error_string(e));
  gyro_tuning_ = pc.gyro;
  accel_tuning_ = pc.accel;

  // Claim what this daemon will own before touching anything: a second
  // daemon started by mistake stops here (exit 78), before it resets the
  // first one's sensors, binds over its socket or rewrites its mirror.
  // As root, the directories those claims live in become the user's first.
  privileges_prepare(options_.privileges, config_);
  server_ = std::make_unique<Server>(io_, *this, config_.socket, options_.activated_fd);
  server_->set_decimate(static_cast<std::uint32_t>(config_.socket.decimate));
  if (config_.mirror.enabled) mirror_ = std::make_unique<IioMirror>(config_.mirror.path, config_);

  source_ = make_source(config_);
  source_->start();

  event_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (event_fd_ < 0) throw std::runtime_error(std::string("eventfd: ") + std::strerror(errno));
  event_.assign(event_fd_);

  server_->listen();
  // The devices are open and the socket bound with its socket.group: root
  // is not needed after this (issue 12); the mirror is the user's own.
  privileges_drop(options_.privileges, config_, server_->activated());
  // As the daemon's own user: nothing of DDS's needs root.
  if (config_.dds.enabled) {
    dds_ = make_dds_publisher(config_.dds, source_->sensors(), pc);
    dds_pending_.resize(kDrainBatch);
  }
  if (mirror_)
    mirror_->create(source_->sensors(), nominal_bandwidth(gyro_tuning_, pc, 0), nominal_bandwidth(accel_tuning_, pc, 3));
  loop_ = std::make_unique<AcquisitionLoop>(*source_, pipeline_, config_.rate_hz, config_.realtime, &Daemon::wake,
                                            this);
}

Daemon::~Daemon() {
  if (loop_) loop_->stop();
  if (server_) server_->shutdown();
  if (mirror_) mirror_->remove();
}

void Daemon::wake(void* self) {
  // Real-time side: one non-blocking write; a full counter just means the
  // I/O thread already has a wake-up pending.
  const std::uint64_t one = 1;
  [[maybe_unused]] ssize_t n = ::write(static_cast<Daemon*>(self)->event_fd_, &one, sizeof one);
}

void Daemon::arm_wakeup() {
  // The counter must be read: Asio re-arms a wait with EPOLL_CTL_MOD, which
  // reports a still-readable eventfd at once, so waiting without reading
  // spins (measured: a whole core).
  event_.async_read_some(asio::buffer(&event_buf_, sizeof event_buf_), [this](boost::system::error_code ec, std::size_t) {
    if (ec == asio::error::operation_aborted) return;
    drain();
    arm_wakeup();
  });
}

void Daemon::setup_io_thread() {
  const config::RealtimeConfig& rt = config_.realtime;
  // Follow the acquisition thread's CPU (whatever it really got), unless told.
  const int cpu = rt.io_cpu ? *rt.io_cpu : loop_->cpu();
  if (pin_current_thread(cpu, "realtime.io_cpu", "I/O")) io_cpu_ = cpu;
  // SCHED_FIFO keeps the clients this thread wakes from preempting it half
  // way through a fan-out of one sample. Never when the cycle itself did not
  // get it: the I/O thread would then preempt the cycle it serves.
  if (rt.io_thread_priority() > 0 && !loop_->realtime_scheduling()) {
    // A warning only when the user asked for it; the default just follows.
    if (rt.io_priority)
      log_warning("realtime.io_priority = %d: not applied, because the acquisition thread has no SCHED_FIFO",
                  *rt.io_priority);
  } else if (make_current_thread_fifo(rt.io_thread_priority(), "realtime.io_priority", "I/O")) {
    io_priority_ = rt.io_thread_priority();
  }
}

void Daemon::drain() {
  // The samples of one wake-up (more than one only when this thread fell
  // behind) go to each client in one write; each sample's latency is taken
  // once that write has been made.
  std::array<std::int64_t, kDrainBatch> stamps;
  std::size_t n = 0;
  const auto flush = [&] {
    server_->uncork();
    const auto now = static_cast<std::int64_t>(drivers::monotonic_ns());
    for (std::size_t i = 0; i < n; ++i) {
      sent_latency_.add(now - stamps[i]);
      recent_latency_.add(now - stamps[i], now);
    }
    // DDS after the socket's clients have theirs: its writes do not delay them.
    if (dds_)
      for (std::size_t i = 0; i < n; ++i) dds_->publish(dds_pending_[i]);
    n = 0;
  };
  server_->cork();
  while (loop_->pop(latest_)) {
    have_latest_ = true;
    ++published_;
    ++rate_count_;
    server_->publish(latest_);
    if (mirror_) mirror_->observe(latest_);
    if (dds_) dds_pending_[n] = latest_;
    stamps[n++] = latest_.fused.t_ns;
    if (n == stamps.size()) {
      flush();
      server_->cork();
    }
  }
  flush();
  if (have_latest_ && !ready_) {
    ready_ = true;
    notifier_.ready(status_line());
    log_info("ready: first fused sample at t = %.3f s", static_cast<double>(latest_.fused.t_ns) * 1e-9);
  }
  // After the samples are out. A timer of its own would cost a wake-up and
  // two timerfd_settime calls per tick.
  if (const auto now = Clock::now(); now >= next_housekeeping_) housekeeping(now);
}

std::string Daemon::status_line() const {
  int in_use = 0;
  for (std::size_t i = 0; i < source_->sensors().size(); ++i) in_use += (latest_.fused.used >> i) & 1u;
  std::ostringstream s;
  s.precision(4);
  s << (measured_rate_ > 0 ? measured_rate_ : config_.rate_hz) << " Hz, " << in_use << "/"
    << source_->sensors().size() << (source_->sensors().size() == 1 ? " sensor" : " sensors") << " in use, "
    << server_->clients() << (server_->clients() == 1 ? " client" : " clients");
  return s.str();
}

std::chrono::milliseconds Daemon::housekeeping_period() const {
  auto tick = std::chrono::duration_cast<std::chrono::milliseconds>(
      std::chrono::duration<double>(1.0 / config_.mirror.rate_hz));
  if (!mirror_ || tick > kMaxTick) tick = kMaxTick;
  if (const auto wd = notifier_.watchdog_interval(); wd.count() > 0)
    tick = std::min(tick, std::chrono::duration_cast<std::chrono::milliseconds>(wd / 4));
  return std::max(tick, std::chrono::milliseconds(1));
}

void Daemon::on_tick() {
  const auto now = Clock::now();
  const auto period = housekeeping_period();
  // Overdue: no sample came to do it, so this timer does, at the period,
  // until one does again. Otherwise it stands by; a quarter of the watchdog
  // interval at most, so that pings go on when cycles run but their reads
  // fail (no samples, no drain()).
  const bool overdue = now >= next_housekeeping_;
  if (overdue) housekeeping(now);
  auto wait = std::chrono::duration_cast<Clock::duration>(period);
  if (!overdue) {
    std::chrono::milliseconds standby = kStandbyTick;
    if (const auto wd = notifier_.watchdog_interval(); wd.count() > 0)
      standby = std::min(standby, std::chrono::duration_cast<std::chrono::milliseconds>(wd / 4));
    wait = std::max(next_housekeeping_ - now, std::chrono::duration_cast<Clock::duration>(standby));
  }
  tick_.expires_after(wait);
  tick_.async_wait([this](boost::system::error_code ec) {
    if (!ec) on_tick();
  });
}

void Daemon::housekeeping(Clock::time_point now) {
  // On a fixed schedule, so that the mirror keeps its rate whatever the
  // samples' spacing; after a gap, from now.
  const auto period = std::chrono::duration_cast<Clock::duration>(housekeeping_period());
  next_housekeeping_ += period;
  if (next_housekeeping_ <= now) next_housekeeping_ = now + period;
  // Watchdog: only while the acquisition thread makes progress.
  const auto wd = notifier_.watchdog_interval();
  if (wd.count() > 0 && now - last_watchdog_ >= wd / 2 - wd / 20) {
    const std::uint64_t cycles = loop_->stats().cycles.load(std::memory_order_relaxed);
    if (cycles != watchdog_cycles_) {
      notifier_.watchdog();
      watchdog_cycles_ = cycles;
    } else {
      log_warning("acquisition stalled: no cycle since the last watchdog ping; not petting the watchdog");
    }
    last_watchdog_ = now;
  }
  if (now - rate_since_ >= std::chrono::seconds(1)) {
    measured_rate_ = static_cast<double>(rate_count_) / std::chrono::duration<double>(now - rate_since_).count();
    rate_count_ = 0;
    rate_since_ = now;
  }
  if (ready_ && now - last_status_ >= std::chrono::seconds(1)) {
    std::string line = status_line();
    if (line != last_status_line_) notifier_.status(line);
    last_status_line_ = std::move(line);
    last_status_ = now;
  }
  if (dds_ && now - last_diagnostics_ >= std::chrono::milliseconds(950)) {  // ROS's diagnostics are 1 Hz
    dds_->publish_status(status());
    last_diagnostics_ = now;
  }
  // (Housekeeping may come a little early: allow 5 % so the mirror keeps its rate.)
  if (mirror_ && now - last_mirror_ >= std::chrono::duration<double>(0.95 / config_.mirror.rate_hz)) {
    auto req = mirror_->poll_writes(settings().gyro_bandwidth_hz, settings().accel_bandwidth_hz, config_.rate_hz);
    codec::SetCommand set;
    set.gyro_bandwidth_hz = req.gyro_bandwidth_hz;
    set.accel_bandwidth_hz = req.accel_bandwidth_hz;
    if (set.gyro_bandwidth_hz || set.accel_bandwidth_hz) {
      if (std::string why = apply_set(set); !why.empty()) {
        log_warning("mirror: %s; reverted", why.c_str());
        mirror_->set_bandwidths(settings().gyro_bandwidth_hz, settings().accel_bandwidth_hz);
      } else {
        log_info("mirror: bandwidths now gyro %g Hz, accel %g Hz", settings().gyro_bandwidth_hz,
                 settings().accel_bandwidth_hz);
      }
    }
    if (have_latest_) mirror_->update(latest_);
    last_mirror_ = now;
  }
}

// The filter's rule at this daemon's rate.
const char* Daemon::bandwidth_error(double hz) const { return fusion::bandwidth_error(hz, config_.rate_hz); }

bool Daemon::set_bandwidth(fusion::SensorType type, double hz, std::string* why) {
  if (const char* e = bandwidth_error(hz)) {
    *why = (type == fusion::SensorType::Gyro ? "gyro_bandwidth: " : "accel_bandwidth: ") + std::string(e) +
           " (" + std::to_string(config_.rate_hz) + " Hz)";
    return false;
  }
  const fusion::FilterTuning t{fusion::FilterTuning::By::Bandwidth, hz};
  if (!loop_->post({type, t})) {
    *why = "busy: too many changes at once, try again";
    return false;
  }
  (type == fusion::SensorType::Gyro ? gyro_tuning_ : accel_tuning_) = t;
  return true;
}

std::string Daemon::apply_set(const codec::SetCommand& set) {
  if (config_.fusion.method == fusion::Method::Average && (set.gyro_bandwidth_hz || set.accel_bandwidth_hz))
    return "fusion.method = \"average\" has no filter to tune";
  std::string why;
  // Validate everything before changing anything.
  const std::string rate = " (" + std::to_string(config_.rate_hz) + " Hz)";
  if (set.gyro_bandwidth_hz)
    if (const char* e = bandwidth_error(*set.gyro_bandwidth_hz)) return "gyro_bandwidth: " + std::string(e) + rate;
  if (set.accel_bandwidth_hz)
    if (const char* e = bandwidth_error(*set.accel_bandwidth_hz)) return "accel_bandwidth: " + std::string(e) + rate;
  if (set.gyro_bandwidth_hz && !set_bandwidth(fusion::SensorType::Gyro, *set.gyro_bandwidth_hz, &why)) return why;
  if (set.accel_bandwidth_hz && !set_bandwidth(fusion::SensorType::Accel, *set.accel_bandwidth_hz, &why)) return why;
  if (set.decimate) server_->set_decimate(*set.decimate);
  if (mirror_) mirror_->set_bandwidths(settings().gyro_bandwidth_hz, settings().accel_bandwidth_hz);
  return "";
}

codec::FilterSettings Daemon::settings() const {
  codec::FilterSettings s;
  const auto& pc = pipeline_config_;  // constant after start-up except the tunings, which we keep here
  s.gyro_bandwidth_hz = nominal_bandwidth(gyro_tuning_, pc, 0);
  s.accel_bandwidth_hz = nominal_bandwidth(accel_tuning_, pc, 3);
  s.decimate = server_->decimate();
  return s;
}

codec::VersionInfo Daemon::version() const {
  codec::VersionInfo v;
  v.release = IMUFUSE_VERSION;
  v.rate_hz = config_.rate_hz / server_->decimate();
  v.sensors = static_cast<int>(source_->sensors().size());
  for (std::size_t i = 0; i < source_->sensors().size(); ++i)
    if (source_->sensors()[i].magn_scale) v.magnetometers |= 1U << i;
  return v;
}

codec::StatusReport Daemon::status() const {
  codec::StatusReport r;
  const AcquisitionStats& st = loop_->stats();
  r.rate_hz = measured_rate_;
  r.samples = published_;
  r.overruns = st.overruns.load(std::memory_order_relaxed);
  const auto j = st.jitter.summary();
  r.jitter_p50_ns = j.p50_ns;
  r.jitter_p99_ns = j.p99_ns;
  r.jitter_max_ns = j.max_ns;
  const auto l = sent_latency_.summary();
  r.latency_p50_ns = l.p50_ns;
  r.latency_p99_ns = l.p99_ns;
  r.latency_max_ns = l.max_ns;
  const auto now = static_cast<std::int64_t>(drivers::monotonic_ns());
  auto pct = [](const RecentHistogram::Summary& h) {
    return codec::Percentiles{h.counts.count, h.counts.p50_ns, h.counts.p99_ns, h.counts.max_ns, h.seconds};
  };
  r.recent_jitter = pct(st.recent_jitter.summary(now));
  r.recent_latency = pct(recent_latency_.summary(now));
  r.clients = static_cast<std::uint32_t>(server_->clients());
  r.dropped = server_->dropped_total();
  r.uptime_s = std::chrono::duration<double>(Clock::now() - started_).count();
  r.settings = settings();
  r.backend = config::backend_name(config_.backend);
  for (const auto& [name, value] : source_->link_counters()) r.link[name] = value;
  if (dds_) r.dds = dds_->counters();
  for (std::size_t i = 0; i < source_->sensors().size(); ++i) {
    codec::SensorStatus s;
    s.index = static_cast<int>(i);
    s.model = source_->sensors()[i].model;
    s.in_use = (latest_.fused.used >> i) & 1u;
    const drivers::MpuCounters c = source_->counters(static_cast<int>(i));
    for (const drivers::MpuCounterField& f : drivers::kMpuCounterFields) s.counters[f.name] = c.*f.member;
    if (!have_latest_) {
      s.health = "unknown";  // no sample yet: not "ok"
    } else {
      const HealthSnapshot& h = latest_.health[i];
      s.health = fusion::health_state_name(h.state);
      s.reason = fusion::health_reason_name(h.reason);
      for (const fusion::NamedCounter& n : fusion::health_counter_list(h.counters)) s.health_counters[n.name] = n.value;
    }
    r.sensors.push_back(std::move(s));
  }
  return r;
}

void Daemon::reload() {
  notifier_.reloading();
  if (!options_.config_path) {
    log_info("SIGHUP: no config file (embedded default); nothing to reload");
    notifier_.reloaded();
    return;
  }
  try {
    config::DaemonConfig fresh = config::load_config_file(*options_.config_path);
    const fusion::PipelineConfig pc = config::to_pipeline_config(fresh);
    // What can change live: the filter tunings, the decimation, the mirror
    // rate. Everything else needs a restart.
    if (pc.gyro.by != fusion::FilterTuning::By::None && loop_->post({fusion::SensorType::Gyro, pc.gyro}))
      gyro_tuning_ = pc.gyro;
    if (pc.accel.by != fusion::FilterTuning::By::None && loop_->post({fusion::SensorType::Accel, pc.accel}))
      accel_tuning_ = pc.accel;
    server_->set_decimate(static_cast<std::uint32_t>(fresh.socket.decimate));
    config_.mirror.rate_hz = fresh.mirror.rate_hz;
    config_.socket.decimate = fresh.socket.decimate;
    if (mirror_) mirror_->set_bandwidths(settings().gyro_bandwidth_hz, settings().accel_bandwidth_hz);
    if (fresh.backend != config_.backend || fresh.sensors.size() != config_.sensors.size() ||
        fresh.rate_hz != config_.rate_hz)
      log_warning("SIGHUP: backend, sensors and rate changes take effect only after a restart");
    if (fresh.dds != config_.dds) log_warning("SIGHUP: [dds] changes take effect only after a restart");
    log_info("reloaded %s: gyro %g Hz, accel %g Hz, decimate %d, mirror %g Hz", options_.config_path->c_str(),
             settings().gyro_bandwidth_hz, settings().accel_bandwidth_hz, fresh.socket.decimate,
             config_.mirror.rate_hz);
  } catch (const std::exception& e) {
    log_error("SIGHUP: %s; keeping the running configuration", e.what());
  }
  notifier_.reloaded();
}

void Daemon::stop(int signal) {
  log_info("%s: stopping", signal == SIGINT ? "SIGINT" : "SIGTERM");
  notifier_.stopping();
  loop_->stop();
  server_->shutdown();
  if (mirror_) mirror_->remove();
  tick_.cancel();
  boost::system::error_code ec;
  event_.cancel(ec);
  signals_.cancel(ec);
  io_.stop();
}

int Daemon::run() {
  SignalWatch watch(signals_, [this] { reload(); }, [this](int sig) { stop(sig); });
  started_ = last_mirror_ = last_watchdog_ = last_status_ = last_diagnostics_ = rate_since_ = Clock::now();
  loop_->start();
  setup_io_thread();  // after the acquisition thread exists, so it inherits none of this
  arm_wakeup();
  log_info("imufused %s: %s backend, %zu sensor%s, %g Hz, socket %s%s%s; acquisition thread CPU %d, SCHED_FIFO %d; "
           "I/O thread CPU %d, SCHED_FIFO %d (as granted; CPU -1: any, SCHED_FIFO 0: normal scheduling)",
           IMUFUSE_VERSION, source_->name(), source_->sensors().size(), source_->sensors().size() == 1 ? "" : "s",
           config_.rate_hz, server_->path().c_str(),
           mirror_ ? ", mirror " : "", mirror_ ? mirror_->root().c_str() : "", loop_->cpu(),
           loop_->realtime_scheduling() ? config_.realtime.priority : 0, io_cpu_, io_priority_);
  if (dds_) log_info("publishing to ROS 2 on %s", dds_->describe().c_str());
  for (const std::string& w : options_.config_warnings) log_warning("%s", w.c_str());
  on_tick();
  io_.run();
  return 0;
}

}  // namespace imufuse::daemon
