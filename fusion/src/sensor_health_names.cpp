// The health model's states, reasons and counters by name: one list for
// every place that shows them (status, top, the mirror, the DDS diagnostics).
#include "imufuse/fusion/sensor_health.hpp"

namespace imufuse::fusion {

const char* health_state_name(HealthState s) {
  switch (s) {
    case HealthState::Ok: return "ok";
    case HealthState::Suspect: return "suspect";
    case HealthState::Excluded: return "excluded";
    case HealthState::Recovering: return "recovering";
  }
  return "unknown";
}

const char* health_reason_name(HealthReason r) {
  switch (r) {
    case HealthReason::None: return "none";
    case HealthReason::Missing: return "missing";
    case HealthReason::Saturated: return "saturated";
    case HealthReason::Stuck: return "stuck";
    case HealthReason::Inconsistent: return "inconsistent";
  }
  return "unknown";
}

std::array<NamedCounter, kHealthCounters> health_counter_list(const HealthCounters& c) {
  return {{{"missing", c.missing},
           {"saturated", c.saturated},
           {"stuck", c.stuck},
           {"inconsistent", c.inconsistent},
           {"outlier", c.outlier},
           {"recovering", c.recovering},
           {"suspected", c.suspected},
           {"excluded", c.excluded},
           {"recovered", c.recovered}}};
}

}  // namespace imufuse::fusion
