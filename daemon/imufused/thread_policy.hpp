// Real-time placement of the calling thread, for the acquisition thread and
// the I/O thread alike. Both follow SPEC §4: when the system says no, warn
// (naming the config key) and carry on with normal scheduling.
#pragma once

namespace imufuse::daemon {

// Pins the calling thread to `cpu` (ignored when < 0). `key` names the
// setting in the warning, e.g. "realtime.cpu"; `thread` says which thread.
bool pin_current_thread(int cpu, const char* key, const char* thread);
// SCHED_FIFO at `priority` (ignored when <= 0). True if granted.
bool make_current_thread_fifo(int priority, const char* key, const char* thread);

}  // namespace imufuse::daemon
