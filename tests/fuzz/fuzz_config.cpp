// imufused.conf as an attacker writes it: every input either parses or is a
// ConfigError naming file:line:column. Anything else that escapes (another
// exception, a crash, a sanitizer report) is a bug the daemon would hit at
// start-up or on SIGHUP.
#include <cstddef>
#include <cstdint>
#include <string>

#include "daemon_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    (void)imufuse::config::parse_config(text, "fuzz.conf");
  } catch (const imufuse::config::ConfigError&) {
  }
  return 0;
}
