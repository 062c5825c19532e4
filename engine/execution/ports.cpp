// The definitions of ports.h.

#include "execution/ports.h"

namespace kvp::execution {

const char* toString(CommandState state) {
  switch (state) {
    case CommandState::kAccepted: return "ACCEPTED";
    case CommandState::kExecuting: return "EXECUTING";
    case CommandState::kSucceeded: return "SUCCEEDED";
    case CommandState::kFailed: return "FAILED";
    case CommandState::kRejected: return "REJECTED";
  }
  return "?";
}

}  // namespace kvp::execution
