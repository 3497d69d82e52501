// What a client session may ask of the daemon. Implemented by the Daemon; a
// test can implement it alone to drive sessions without the rest.
#pragma once

#include <string>

#include "acquisition_loop.hpp"
#include "protocol_codec.hpp"

namespace imufuse::daemon {

class SessionHost {
 public:
  virtual ~SessionHost() = default;
  virtual codec::VersionInfo version() const = 0;
  virtual codec::StatusReport status() const = 0;
  // The latest published sample, or null before the first one.
  virtual const OutputSample* latest() const = 0;
  // Applies a `set` from an authorised peer; returns "" or a one-line error.
  virtual std::string apply_set(const codec::SetCommand& set) = 0;
  virtual codec::FilterSettings settings() const = 0;
  // Non-empty when the daemon is not running its sensors at all (standby.hpp):
  // every command but `version` is answered with this ERROR.
  virtual std::string unavailable() const { return {}; }
};

}  // namespace imufuse::daemon
