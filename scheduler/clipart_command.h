#ifndef PARSIMONY_SCHEDULER_CLIPART_COMMAND_H_
#define PARSIMONY_SCHEDULER_CLIPART_COMMAND_H_

#include <memory>

#include "scheduler/command.h"

namespace parsimony::scheduler {

std::unique_ptr<Command> MakeClipartCommand();

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_CLIPART_COMMAND_H_
