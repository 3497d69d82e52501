#include "proc_stats.hpp"

#include <sys/vfs.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "report_util.hpp"

namespace imufuse::report {

namespace {

// Fields of /proc/PID[/task/TID]/stat after "(comm)": element k is field k + 3.
std::vector<std::string> stat_fields(const std::string& path, std::string* comm = nullptr) {
  const std::string s = slurp(path);
  const std::size_t open = s.find('('), close = s.rfind(')');
  if (open == std::string::npos || close == std::string::npos) return {};
  if (comm) *comm = s.substr(open + 1, close - open - 1);
  std::istringstream in(s.substr(close + 1));
  std::vector<std::string> f;
  for (std::string w; in >> w;) f.push_back(w);
  return f;
}

long long ticks_of(const std::vector<std::string>& f) {  // utime (14) + stime (15)
  if (f.size() < 13) return 0;
  return std::atoll(f[11].c_str()) + std::atoll(f[12].c_str());
}

}  // namespace

CpuSnap cpu_snap(pid_t pid) {
  CpuSnap c;
  const std::string base = "/proc/" + std::to_string(pid);
  c.ticks = ticks_of(stat_fields(base + "/stat"));
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(base + "/task", ec)) {
    const int tid = std::atoi(e.path().filename().c_str());
    ThreadSnap t;
    const auto f = stat_fields(e.path().string() + "/stat", &t.comm);
    if (f.empty()) continue;
    t.ticks = ticks_of(f);
    if (f.size() > 38) {
      t.rt_priority = std::atoi(f[37].c_str());  // field 40
      t.policy = std::atoi(f[38].c_str());       // field 41
    }
    std::istringstream sched(slurp(e.path().string() + "/schedstat"));
    long long wait_ns = 0;
    sched >> t.run_ns >> wait_ns >> t.slices;
    c.threads[tid] = t;
  }
  c.wall = std::chrono::steady_clock::now();
  return c;
}

CpuUse cpu_between(const CpuSnap& a, const CpuSnap& b) {
  CpuUse u;
  const double wall = std::chrono::duration<double>(b.wall - a.wall).count();
  const double tck = static_cast<double>(sysconf(_SC_CLK_TCK));
  u.pct = 100.0 * static_cast<double>(b.ticks - a.ticks) / tck / wall;
  long long run = 0;
  for (const auto& [tid, t] : b.threads) {
    auto it = a.threads.find(tid);
    const long long dr = t.run_ns - (it == a.threads.end() ? 0 : it->second.run_ns);
    const long long ds = t.slices - (it == a.threads.end() ? 0 : it->second.slices);
    run += dr;
    const double pct = 100.0 * static_cast<double>(dr) * 1e-9 / wall;
    if (!u.per_thread.empty()) u.per_thread += ", ";
    u.per_thread += fmt("%s %.2f %% %.0f/s", t.comm.c_str(), pct, static_cast<double>(ds) / wall);
  }
  u.sched_pct = 100.0 * static_cast<double>(run) * 1e-9 / wall;
  return u;
}

Mem mem_of(pid_t pid) {
  Mem m;
  std::istringstream in(slurp("/proc/" + std::to_string(pid) + "/status"));
  for (std::string line; std::getline(in, line);) {
    double* dst = line.rfind("VmRSS:", 0) == 0 ? &m.rss
                  : line.rfind("VmHWM:", 0) == 0 ? &m.hwm
                  : line.rfind("VmLck:", 0) == 0 ? &m.locked
                                                 : nullptr;
    if (dst) *dst = 1024.0 * std::strtod(line.c_str() + 6, nullptr);  // kB
  }
  return m;
}

std::string fs_type(const std::string& path) {
  struct statfs st{};
  if (::statfs(path.c_str(), &st) != 0) return "?";
  switch (static_cast<unsigned long>(st.f_type)) {
    case 0x01021994UL: return "tmpfs";
    case 0xEF53UL: return "ext2/3/4";
    case 0x9123683EUL: return "btrfs";
    case 0x58465342UL: return "xfs";
    case 0x794C7630UL: return "overlayfs";
    default: return fmt("fs magic 0x%lx", static_cast<unsigned long>(st.f_type));
  }
}

std::string loadavg() {
  std::istringstream in(slurp("/proc/loadavg"));
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

}  // namespace imufuse::report
