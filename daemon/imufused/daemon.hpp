// imufused as one object: start-up, the I/O thread's event loop, reload and
// shutdown. Owns the acquisition thread, the socket server, the IIO mirror
// and the sd-daemon notifications. Only this file and server/session touch
// Asio.
#pragma once

#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it under C++20
#include <boost/asio.hpp>
#include <array>
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "acquisition_loop.hpp"
#include "acquisition_source.hpp"
#include "daemon_config.hpp"
#include "iio_mirror.hpp"
#include "notifier.hpp"
#include "privileges.hpp"
#include "recent_histogram.hpp"
#include "sample_publisher.hpp"
#include "server.hpp"
#include "session_host.hpp"

namespace imufuse::daemon {

struct DaemonOptions {
  std::optional<std::string> config_path;  // none: --simulate's embedded default
  std::optional<std::string> socket_path;
  std::optional<std::string> mirror_path;
  std::optional<double> rate_hz;
  PrivilegePlan privileges;  // what to do about root (privileges_plan)
  int activated_fd = -1;     // systemd's listening socket (activation_socket()), or -1
  // config::check_on_host()'s warnings: logged once the daemon runs, so that a
  // start that fails says one thing, the reason it failed.
  std::vector<std::string> config_warnings;
};

class Daemon final : public SessionHost {
 public:
  // Start-up: throws config::ConfigError (exit 78) or std::runtime_error.
  Daemon(config::DaemonConfig config, DaemonOptions options);
  ~Daemon() override;

  // Runs until SIGTERM/SIGINT; returns the exit status.
  int run();

  // SessionHost
  codec::VersionInfo version() const override;
  codec::StatusReport status() const override;
  const OutputSample* latest() const override { return have_latest_ ? &latest_ : nullptr; }
  std::string apply_set(const codec::SetCommand& set) override;
  codec::FilterSettings settings() const override;

 private:
  void arm_wakeup();
  void setup_io_thread();
  void drain();
  void on_tick();  // the housekeeping timer
  void housekeeping(std::chrono::steady_clock::time_point now);
  std::chrono::milliseconds housekeeping_period() const;
  void reload();
  void stop(int signal);
  std::string status_line() const;
  bool set_bandwidth(fusion::SensorType type, double hz, std::string* why);
  const char* bandwidth_error(double hz) const;
  static void wake(void* self);

  config::DaemonConfig config_;
  DaemonOptions options_;
  boost::asio::io_context io_;
  std::unique_ptr<AcquisitionSource> source_;
  fusion::PipelineConfig pipeline_config_;  // what pipeline_ was configured with
  fusion::Pipeline pipeline_;
  std::unique_ptr<AcquisitionLoop> loop_;
  std::unique_ptr<Server> server_;
  std::unique_ptr<IioMirror> mirror_;
  std::unique_ptr<SamplePublisher> dds_;  // [dds] enabled
  // The samples of one drain() batch, published to DDS once the socket has them.
  static constexpr std::size_t kDrainBatch = 16;
  std::vector<OutputSample> dds_pending_;  // kDrainBatch of them with [dds], else none
  Notifier notifier_;
  int event_fd_ = -1;
  boost::asio::posix::stream_descriptor event_;
  std::uint64_t event_buf_ = 0;
  boost::asio::signal_set signals_;
  boost::asio::steady_timer tick_;
  OutputSample latest_{};
  bool have_latest_ = false;
  int io_cpu_ = -1, io_priority_ = 0;  // what the I/O thread got
  // t_ns -> handed to every client; only the I/O thread writes it.
  JitterHistogram sent_latency_;
  RecentHistogram recent_latency_;
  bool ready_ = false;
  std::uint64_t published_ = 0;
  // Tuning as the user set it (the pipeline's copy lives in the RT thread).
  fusion::FilterTuning gyro_tuning_{}, accel_tuning_{};
  std::chrono::steady_clock::time_point started_, last_mirror_, last_watchdog_, last_status_, last_diagnostics_;
  std::chrono::steady_clock::time_point next_housekeeping_{};  // due now, at the start
  std::uint64_t watchdog_cycles_ = 0;
  // The published rate, measured over the last status period.
  std::uint64_t rate_count_ = 0;
  std::chrono::steady_clock::time_point rate_since_;
  double measured_rate_ = 0;
  std::string last_status_line_;
};

}  // namespace imufuse::daemon
