// Progress reporting and cancellation shared by every long-running stage: a stage calls
// report(stage, fraction); a callback returning false asks the stage to stop with
// ErrorCode::Cancelled at its next check.
#pragma once

#include <functional>
#include <string>

#include "icomp/core/error.hpp"

namespace icomp {

// fraction in [0, 1] within the named stage; return false to cancel.
using ProgressCallback = std::function<bool(const std::string& stage, double fraction)>;

class Progress {
 public:
  Progress() = default;
  Progress(ProgressCallback callback) : callback_(std::move(callback)) {}

  // Reports and returns Cancelled when the callback asked to stop.
  Status report(const std::string& stage, double fraction) const {
    if (callback_ && !callback_(stage, fraction))
      return make_error(ErrorCode::Cancelled, "cancelled during " + stage);
    return {};
  }

 private:
  ProgressCallback callback_;
};

}  // namespace icomp
