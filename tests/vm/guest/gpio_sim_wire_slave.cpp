#include "gpio_sim_wire_slave.hpp"

#include <fcntl.h>
#include <glob.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/eventfd.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string_view>
#include <system_error>

#include "imufuse/drivers/monotonic_clock.hpp"
#include "imufuse/drivers/parallel_bus.hpp"
#include "imufuse/drivers/sim/i2c_wire_slave.hpp"
#include "imufuse/drivers/sim/sim_mpu.hpp"

namespace imufuse::vmtest {
namespace {

constexpr const char* kTracing = "/sys/kernel/tracing";
// Above imufused's default realtime.priority (50): a real-time master on the
// reader's CPU is preempted too.
constexpr int kReaderPriority = 90;

std::runtime_error os_error(const std::string& what, int err) {
  return std::runtime_error(what + ": " + std::strerror(err));
}

// tracefs files take one write(); a stream could split or buffer it.
void write_file(const std::string& path, const std::string& text) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC);
  if (fd < 0) throw os_error("cannot open " + path, errno);
  const ssize_t n = ::write(fd, text.data(), text.size());
  const int err = errno;
  ::close(fd);
  if (n != static_cast<ssize_t>(text.size())) throw os_error("cannot write '" + text + "' to " + path, err);
}

std::string read_line(const std::string& path) {
  std::ifstream f(path);
  std::string s;
  if (!f || !std::getline(f, s)) throw std::runtime_error("cannot read " + path);
  return s;
}

std::vector<std::string> glob_all(const std::string& pattern) {
  glob_t g{};
  std::vector<std::string> out;
  if (::glob(pattern.c_str(), 0, nullptr, &g) == 0) out.assign(g.gl_pathv, g.gl_pathv + g.gl_pathc);
  ::globfree(&g);
  return out;
}

// "gpio == 529 || gpio == 530": the event filter for a set of lines.
std::string gpio_filter(const std::vector<unsigned>& gpios) {
  std::string f;
  for (unsigned g : gpios) f += (f.empty() ? "" : " || ") + std::string("gpio == ") + std::to_string(g);
  return f;
}

bool parse_unsigned(std::string_view& s, unsigned& out) {
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  if (r.ec != std::errc()) return false;
  s.remove_prefix(static_cast<std::size_t>(r.ptr - s.data()));
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  return true;
}

}  // namespace

// ---- where the lines are -----------------------------------------------------

GpioSimLines GpioSimLines::find(const std::string& name_or_label) {
  std::string want = name_or_label;
  if (want.rfind("/dev/", 0) == 0) want.erase(0, 5);
  for (const std::string& dev : glob_all("/sys/devices/platform/gpio-sim.*")) {
    // One bank per device, as GpioSimChip makes them: its chip device and,
    // beside it, the legacy sysfs class dir with the label and the base.
    const auto chips = glob_all(dev + "/gpiochip*");
    const auto legacy = glob_all(dev + "/gpio/gpiochip*");
    if (chips.size() != 1 || legacy.size() != 1) continue;
    GpioSimLines lines;
    lines.chip_name = chips[0].substr(chips[0].rfind('/') + 1);
    if (want != lines.chip_name && want != read_line(legacy[0] + "/label")) continue;
    lines.sysfs_dir = chips[0];
    lines.base = static_cast<unsigned>(std::stoul(read_line(legacy[0] + "/base")));
    return lines;
  }
  throw std::runtime_error("no single-bank gpio-sim chip named or labelled '" + name_or_label + "'");
}

std::string GpioSimLines::attribute_path(unsigned line, const std::string& attr) const {
  return sysfs_dir + "/sim_gpio" + std::to_string(line) + "/" + attr;
}

SimLinePull::SimLinePull(const GpioSimLines& lines, unsigned line) : path_(lines.attribute_path(line, "pull")) {
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd_ < 0) throw os_error("cannot open " + path_, errno);
}

SimLinePull::~SimLinePull() {
  if (fd_ >= 0) ::close(fd_);
}

void SimLinePull::set(bool up) {
  // sysfs ignores the offset of a store; pwrite keeps the fd reusable.
  const std::string_view text = up ? "pull-up" : "pull-down";
  if (::pwrite(fd_, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
    throw os_error("cannot write " + std::string(text) + " to " + path_, errno);
  }
  up_ = up;
}

// ---- one emulated bus --------------------------------------------------------

struct GpioSimWireSlave::Bus {
  Bus(const GpioSimLines& lines, unsigned scl_line, unsigned sda_line, const WireSlaveConfig& c)
      : scl(scl_line), sda(sda_line), mpu(c.model, c.address), wire(mpu), scl_pull(lines, scl_line),
        sda_pull(lines, sda_line) {}

  unsigned scl, sda;
  drivers::sim::SimMpu mpu;
  drivers::sim::I2cWireSlave wire;  // refers to mpu: a Bus never moves
  SimLinePull scl_pull, sda_pull;
  bool fed_scl = true, fed_sda = true;  // the levels the wire slave saw last
  bool held = false;                    // the gate: SCL pulled down by the slave

  // The master's progress, which the gate follows.
  bool in_txn = false;
  int pos = 0;   // bit of the byte, 1..8 data and 9 the ACK; 0 right after a START
  int byte = 0;  // 0 = the address byte
  bool reading = false;     // the address byte had R/W = 1
  bool addressed = false;   // this device ACKed the address
  bool master_ack = false;  // the master ACKed the read byte that just ended
  bool may_stop = false;    // this byte's first rise may be a STOP or a repeated START
  bool awaiting_sample = false;  // the master has not yet sampled the last rise
  bool slave_bit = false;        // the slave drives the bit of the last rise
  bool pending_gate = false;     // gate once the master moves on from this high
};

GpioSimWireSlave::GpioSimWireSlave(GpioSimLines lines, WireSlaveConfig config)
    : lines_(std::move(lines)), config_(std::move(config)) {
  const auto& scl = config_.scl;
  const auto& sda = config_.sda;
  if (sda.empty() || sda.size() > drivers::kMaxBuses) throw std::invalid_argument("need 1 to 8 SDA lines");
  if (scl.size() != sda.size()) {
    // A shared SCL would need one gate for all buses; the board and the tests have one per bus.
    throw std::invalid_argument("need one SCL line per SDA line (a shared SCL is not emulated)");
  }
  unsigned top = 0;
  for (std::size_t b = 0; b < sda.size(); ++b) top = std::max({top, scl[b], sda[b]});
  line_.resize(top + 1);
  for (std::size_t b = 0; b < sda.size(); ++b) {
    for (unsigned l : {scl[b], sda[b]}) {
      if (line_[l].bus >= 0) throw std::invalid_argument("line " + std::to_string(l) + " is used twice");
      line_[l].bus = static_cast<int>(b);
      line_[l].scl = l == scl[b];
    }
  }
  buses_.resize(sda.size());
  for (std::size_t b = 0; b < sda.size(); ++b) {
    if (!(config_.buses >> b & 1U)) {
      line_[scl[b]].bus = line_[sda[b]].bus = -1;  // no device: nothing to watch there
      continue;
    }
    buses_[b] = std::make_unique<Bus>(lines_, scl[b], sda[b], config_);
    ++device_count_;
    if (config_.data) {
      buses_[b]->mpu.set_data_source([f = config_.data, b](std::uint64_t i) { return f(b, i); });
    }
  }
  if (!device_count_) throw std::invalid_argument("no bus has a device");
}

GpioSimWireSlave::~GpioSimWireSlave() {
  try {
    stop();
  } catch (const std::exception&) {
  }
}

// ---- the trace instance ------------------------------------------------------

// An instance of our own: its buffer, filters and options leave the global
// trace alone. It outlives the slaves, recording off, for the next ones on the
// chip: under TCG making one takes a second (a directory per kernel event),
// turning an event on or off patches kernel text, and a new clock or filter
// waits for RCU. So a setting is written only when it differs. Returns the
// instance's trace_pipe, non-blocking.
int GpioSimWireSlave::make_instance(const std::string& dir, const char* buffer_kb, const std::string& directions,
                                    const std::string& reads) {
  struct stat st{};
  if (::stat(dir.c_str(), &st) != 0 && ::mkdir(dir.c_str(), 0755) != 0) throw os_error("cannot create " + dir, errno);
  const auto set = [](const std::string& path, const std::string& text) {
    if (read_line(path) != text) write_file(path, text);
  };
  write_file(dir + "/tracing_on", "0");  // nothing recorded until the filters are right
  set(dir + "/buffer_size_kb", buffer_kb);
  // trace_pipe merges the CPUs' buffers by timestamp: the clock must agree across CPUs.
  if (read_line(dir + "/trace_clock").find("[mono]") == std::string::npos) write_file(dir + "/trace_clock", "mono");
  // Shorter lines, cheaper to format and to parse; the parser copes either way.
  try {
    set(dir + "/options/context-info", "0");
  } catch (const std::exception&) {
  }
  const std::string events = dir + "/events/gpio/";
  set(events + "gpio_direction/filter", directions.empty() ? "none" : directions);
  set(events + "gpio_direction/enable", directions.empty() ? "0" : "1");
  set(events + "gpio_value/filter", reads);
  set(events + "gpio_value/enable", "1");
  const int fd = ::open((dir + "/trace_pipe").c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw os_error("cannot open " + dir + "/trace_pipe", errno);
  char buf[4096];
  while (::read(fd, buf, sizeof buf) > 0) {  // what the slaves before left unread
  }
  write_file(dir + "/tracing_on", "1");
  return fd;
}

void GpioSimWireSlave::set_up_trace() {
  struct stat st{};
  if (::stat((std::string(kTracing) + "/events/gpio").c_str(), &st) != 0) {
    throw std::runtime_error(std::string("no gpio trace events under ") + kTracing + " (tracefs not mounted?)");
  }
  std::vector<unsigned> all, scl;
  for (const auto& b : buses_) {
    if (!b) continue;
    all.insert(all.end(), {lines_.base + b->scl, lines_.base + b->sda});
    scl.push_back(lines_.base + b->scl);
  }
  // Every direction change is master intent; of the reads only SCL's matter (the gate).
  const std::string reads = "get == 1 && (" + gpio_filter(scl) + ")";
  const std::string base = std::string(kTracing) + "/instances/imufuse-wire-" + lines_.chip_name;
  // Ample: the master is gated to the slave's pace, so the backlog stays short.
  trace_fd_ = make_instance(instances_.emplace_back(base), "1024", gpio_filter(all), reads);
  // The doorbell: only the master's reads, where an answer is due, wake a pinned
  // reader; woken by directions too, it would preempt each bulk set 8 times.
  if (config_.cpu >= 0) bell_fd_ = make_instance(instances_.emplace_back(base + "-bell"), "64", "", reads);
}

void GpioSimWireSlave::tear_down_trace() {
  for (int* fd : {&trace_fd_, &bell_fd_}) {
    if (*fd >= 0) ::close(*fd);
    *fd = -1;
  }
  for (const std::string& dir : instances_) {
    try {
      write_file(dir + "/tracing_on", "0");
    } catch (const std::exception&) {
    }
  }
  instances_.clear();
}

void GpioSimWireSlave::start() {
  if (thread_.joinable()) return;
  set_up_trace();
  for (auto& b : buses_) {
    if (!b) continue;
    b->scl_pull.set(true);  // the bus idles released
    b->sda_pull.set(true);
  }
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_fd_ < 0) throw os_error("eventfd", errno);
  stopping_ = false;
  thread_ = std::thread([this] { run(); });
  if (config_.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(config_.cpu, &set);
    sched_param param{};
    param.sched_priority = kReaderPriority;
    int err = pthread_setaffinity_np(thread_.native_handle(), sizeof set, &set);
    if (!err) err = pthread_setschedparam(thread_.native_handle(), SCHED_FIFO, &param);
    if (err) {
      stop();
      throw os_error("cannot run the reader on CPU " + std::to_string(config_.cpu) + " at SCHED_FIFO", err);
    }
  }
}

void GpioSimWireSlave::stop() {
  if (thread_.joinable()) {
    stopping_ = true;
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
    thread_.join();
  }
  if (wake_fd_ >= 0) ::close(wake_fd_);
  wake_fd_ = -1;
  {
    std::lock_guard lock(mutex_);
    release_all();
  }
  tear_down_trace();
}

// ---- the reader --------------------------------------------------------------

void GpioSimWireSlave::run() {
  std::vector<char> buf(16384);
  const bool pinned = config_.cpu >= 0;
  std::uint64_t last = drivers::monotonic_ns();
  try {
    while (!stopping_.load(std::memory_order_relaxed)) {
      // The bell first: a read logged after this is in the log read next,
      // or rings again.
      if (pinned) {
        while (::read(bell_fd_, buf.data(), buf.size()) > 0) {
        }
      }
      ssize_t n;
      while ((n = ::read(trace_fd_, buf.data(), buf.size())) > 0) {
        std::lock_guard lock(mutex_);
        process(buf.data(), static_cast<std::size_t>(n));
        if (!error_.empty()) throw std::runtime_error(error_);
        last = drivers::monotonic_ns();
      }
      if (n < 0 && errno != EAGAIN && errno != EINTR) throw os_error("reading the trace of " + lines_.chip_name, errno);
      // Unpinned, spin while the master is active: a sleeping reader wakes a
      // millisecond or more late under TCG. Pinned beside the master, sleep,
      // or the master never runs; look anyway after a quiet spell, for the
      // directions no read follows (the last STOP).
      if (!pinned && drivers::monotonic_ns() - last < config_.spin_ns) continue;
      pollfd fds[2] = {{pinned ? bell_fd_ : trace_fd_, POLLIN, 0}, {wake_fd_, POLLIN, 0}};
      if (::poll(fds, 2, pinned ? 5 : -1) < 0 && errno != EINTR) throw os_error("poll", errno);
      last = drivers::monotonic_ns();
    }
  } catch (const std::exception& e) {
    std::lock_guard lock(mutex_);
    error_ = e.what();
  }
  // Whatever stopped the reader, leave the wires released, not stuck low.
  std::lock_guard lock(mutex_);
  try {
    release_all();
  } catch (const std::exception& e) {
    if (error_.empty()) error_ = e.what();
  }
}

void GpioSimWireSlave::process(const char* text, std::size_t size) {
  partial_.append(text, size);
  std::size_t begin = 0;
  for (std::size_t nl; (nl = partial_.find('\n', begin)) != std::string::npos; begin = nl + 1) {
    on_line(partial_.data() + begin, partial_.data() + nl);
    if (!error_.empty()) break;
  }
  partial_.erase(0, begin);
}

// "gpio_direction: 529  in (0)", "gpio_value: 529 get 1", with or without the
// context columns in front; "CPU:1 [LOST 12 EVENTS]" when the buffer overran.
void GpioSimWireSlave::on_line(const char* begin, const char* end) {
  const std::string_view line(begin, static_cast<std::size_t>(end - begin));
  constexpr std::string_view kDirection = "gpio_direction: ", kValue = "gpio_value: ";
  std::size_t at;
  unsigned gpio = 0;
  if ((at = line.find(kDirection)) != std::string_view::npos) {
    std::string_view rest = line.substr(at + kDirection.size());
    if (!parse_unsigned(rest, gpio)) return;
    ++stats_.events;
    if (gpio >= lines_.base && gpio - lines_.base < line_.size()) {
      on_direction(gpio - lines_.base, rest.rfind("in", 0) == 0);
    }
  } else if ((at = line.find(kValue)) != std::string_view::npos) {
    std::string_view rest = line.substr(at + kValue.size());
    if (!parse_unsigned(rest, gpio) || rest.rfind("get ", 0) != 0) return;
    ++stats_.events;
    if (gpio >= lines_.base && gpio - lines_.base < line_.size()) on_get(gpio - lines_.base, rest.substr(4) != "0");
  } else if ((at = line.find("[LOST ")) != std::string_view::npos) {
    std::string_view rest = line.substr(at + 6);
    unsigned lost = 0;
    parse_unsigned(rest, lost);
    stats_.lost += lost ? lost : 1;
    error_ = "the trace buffer lost " + std::to_string(lost) + " events: the decoding is off";
  }
}

// ---- decoding the master -----------------------------------------------------

void GpioSimWireSlave::on_direction(unsigned offset, bool in) {
  if (!sample_.empty()) end_sample();
  Line& l = line_[offset];
  l.released = in;
  if (l.bus >= 0) feed(*buses_[static_cast<std::size_t>(l.bus)]);
}

// The wire slave sees the master's intent ANDed with its own SDA, as on a
// wire; the slave's SCL gate is no part of it, so no edge is moved or lost.
void GpioSimWireSlave::feed(Bus& b) {
  const std::uint64_t now = drivers::monotonic_ns();  // for the device's stretch faults only
  const bool scl = line_[b.scl].released;
  const bool master_sda = line_[b.sda].released;
  bool sda = master_sda && b.wire.sda_out();
  const bool rise = scl && !b.fed_scl;
  const bool fall = !scl && b.fed_scl;
  const bool start = scl && b.fed_scl && b.fed_sda && !sda;
  const bool stop = scl && b.fed_scl && !b.fed_sda && sda;
  if (rise) on_rise(b, master_sda);
  b.wire.on_lines(scl, sda, now);
  // An ACK pulls the line the slave itself sees (SimWirePort::resolve does the same).
  for (int round = 0; round < 4 && (master_sda && b.wire.sda_out()) != sda; ++round) {
    sda = master_sda && b.wire.sda_out();
    b.wire.on_lines(scl, sda, now);
  }
  b.fed_scl = scl;
  b.fed_sda = sda;
  if (start) {
    on_start(b);
  } else if (stop) {
    on_stop(b);
  } else if (fall) {
    on_fall(b);
  }
  // After the gate: when both move, the gate is what makes the master wait.
  sync_sda(b);
}

void GpioSimWireSlave::on_rise(Bus& b, bool master_sda) {
  b.awaiting_sample = true;
  b.slave_bit = false;
  b.pending_gate = false;
  gated_since_rise_ = false;
  if (!b.in_txn) return;
  if (b.pos == 9) {
    // After a write byte's ACK or a NACKed read byte the master may stop.
    b.may_stop = b.byte > 0 && (!b.reading || !b.master_ack);
    b.pos = 1;
    ++b.byte;
  } else {
    ++b.pos;
  }
  if (b.byte == 0 && b.pos == 8) b.reading = master_sda;
  if (b.byte == 0 && b.pos == 9) b.addressed = !b.wire.sda_out();  // its ACK, set at the last fall
  if (b.byte > 0 && b.reading && b.pos == 9) b.master_ack = !master_sda;
  // After a NACKed read byte the next rise is a STOP's or a repeated START's.
  const bool read_data = b.byte > 0 && b.reading && !(b.pos == 1 && b.may_stop);
  b.slave_bit = b.addressed && (b.pos == 9 ? !(b.byte > 0 && b.reading) : read_data);
}

void GpioSimWireSlave::on_fall(Bus& b) {
  // A gate the master did not wait for: it went on without the other buses
  // reading high (this one's device was dropped by the engine).
  if (b.pending_gate) {
    b.pending_gate = false;
    if (!b.held) hold(b, true);
  }
  // A fall after the first bit of a byte proves that bit was data, not the
  // rise of a STOP: seven more bits follow, so the deferred gate can go on.
  if (!b.in_txn || b.pos != 1 || !b.may_stop) return;
  b.may_stop = false;
  if (b.addressed && !b.held) hold(b, true);
}

void GpioSimWireSlave::on_start(Bus& b) {
  b.in_txn = true;
  b.pos = 0;
  b.byte = 0;
  b.reading = b.addressed = b.master_ack = b.may_stop = b.pending_gate = false;
  // The address byte follows, never a STOP: gate at once.
  if (!b.held) hold(b, true);
}

void GpioSimWireSlave::on_stop(Bus& b) {
  b.in_txn = false;
  b.may_stop = b.pending_gate = false;
  if (b.held) hold(b, false);  // an idle bus must read high at the next START
}

// One line of the master's bulk read. Every bulk get logs all its lines in
// bulk order, so a line seen twice starts the next read, and so does any
// direction event (the master moved a line).
void GpioSimWireSlave::on_get(unsigned offset, bool high) {
  const Line& l = line_[offset];
  if (l.bus < 0 || !l.scl) return;
  const std::uint32_t bit = 1U << l.bus;
  if (sample_buses_ & bit) end_sample();
  sample_.push_back(Read{static_cast<std::size_t>(l.bus), high, l.released});
  sample_buses_ |= bit;
  if (sample_.size() == device_count_) end_sample();
}

// A whole read of the SCL lines by the master, which had released them.
void GpioSimWireSlave::end_sample() {
  // The master moves on only when every SCL it waits for reads high; a bus
  // that read high while another was still gated must not be gated again
  // yet, or the master, still waiting, would find it low on its next poll.
  bool all_high = true;
  for (const Read& r : sample_) all_high = all_high && (r.high || !r.released);
  for (const Read& r : sample_) {
    Bus& b = *buses_[r.bus];
    if (!r.released) continue;
    if (!r.high) {
      // Read low while the gate is held: the master waits on the last rise,
      // and everything before this read has been answered. Let it go.
      if (b.held) {
        hold(b, false);
        ++stats_.gated;
        gated_since_rise_ = true;
      }
    } else if (!b.held && gate_next(b)) {
      b.pending_gate = true;
    }
  }
  if (all_high) {
    // The master saw SCL high everywhere and moves on: gate its next rise.
    for (const Read& r : sample_) {
      Bus& b = *buses_[r.bus];
      if (b.awaiting_sample) {
        b.awaiting_sample = false;
        if (b.slave_bit && !gated_since_rise_) ++stats_.ungated;
      }
      if (b.pending_gate) {
        b.pending_gate = false;
        if (!b.held) hold(b, true);
      }
    }
  }
  sample_.clear();
  sample_buses_ = 0;
}

// Whether to gate the next rise, the master having seen the high of bit `pos`.
bool GpioSimWireSlave::gate_next(const Bus& b) const {
  if (!b.in_txn) return false;
  if (b.byte == 0) return b.pos < 9 || b.addressed;  // the ACK comes, then data
  if (!b.addressed) return false;                    // not ours: the slave drives nothing
  if (b.pos == 9) return !b.reading || b.master_ack;  // after a NACKed read byte comes the STOP
  return !(b.pos == 1 && b.may_stop);                 // may be a STOP's rise: wait for its fall
}

void GpioSimWireSlave::hold(Bus& b, bool low) {
  b.scl_pull.set(!low);
  b.held = low;
  ++stats_.pull_writes;
}

void GpioSimWireSlave::sync_sda(Bus& b) {
  if (b.sda_pull.up() == b.wire.sda_out()) return;
  b.sda_pull.set(b.wire.sda_out());
  ++stats_.pull_writes;
}

void GpioSimWireSlave::release_all() {
  for (auto& b : buses_) {
    if (!b) continue;
    b->scl_pull.set(true);
    b->sda_pull.set(true);
    b->held = false;
  }
}

// ---- what the tests read -----------------------------------------------------

const GpioSimWireSlave::Bus* GpioSimWireSlave::bus(std::size_t index) const {
  if (!has_device(index)) throw std::out_of_range("bus " + std::to_string(index) + " has no device");
  return buses_[index].get();
}

bool GpioSimWireSlave::has_device(std::size_t b) const { return b < buses_.size() && buses_[b]; }

std::uint8_t GpioSimWireSlave::peek(std::size_t b, std::uint8_t reg) const {
  std::lock_guard lock(mutex_);
  return bus(b)->mpu.peek(reg);
}

WireSlaveBusCounts GpioSimWireSlave::counts(std::size_t b) const {
  std::lock_guard lock(mutex_);
  const Bus* d = bus(b);
  return WireSlaveBusCounts{d->mpu.samples_latched(), d->wire.starts(), d->wire.stops()};
}

WireSlaveStats GpioSimWireSlave::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

std::string GpioSimWireSlave::error() const {
  std::lock_guard lock(mutex_);
  return error_;
}

}  // namespace imufuse::vmtest
