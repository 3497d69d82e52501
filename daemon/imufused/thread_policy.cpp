#include "thread_policy.hpp"

#include <pthread.h>
#include <sched.h>

#include <cstring>

#include "log.hpp"

namespace imufuse::daemon {

bool pin_current_thread(int cpu, const char* key, const char* thread) {
  if (cpu < 0) return false;
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (int e = pthread_setaffinity_np(pthread_self(), sizeof set, &set)) {
    log_warning("%s = %d: cannot pin the %s thread (%s)", key, cpu, thread, std::strerror(e));
    return false;
  }
  return true;
}

bool make_current_thread_fifo(int priority, const char* key, const char* thread) {
  if (priority <= 0) return false;
  sched_param sp{};
  sp.sched_priority = priority;
  if (int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp)) {
    log_warning("%s = %d: SCHED_FIFO not permitted (%s); the %s thread runs with normal scheduling", key, priority,
                std::strerror(e), thread);
    return false;
  }
  return true;
}

}  // namespace imufuse::daemon
