#ifndef PARSIMONY_SCHEDULER_DPP_LINES_COMMAND_H_
#define PARSIMONY_SCHEDULER_DPP_LINES_COMMAND_H_

#include <memory>

#include "scheduler/command.h"

namespace parsimony::scheduler {

// `parsimony dpp lines`: line networks (models/dpp/lines.h, thesis 6.3.1).
std::unique_ptr<Command> MakeDppLinesCommand();

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_DPP_LINES_COMMAND_H_
