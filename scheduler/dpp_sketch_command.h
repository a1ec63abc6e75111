#ifndef PARSIMONY_SCHEDULER_DPP_SKETCH_COMMAND_H_
#define PARSIMONY_SCHEDULER_DPP_SKETCH_COMMAND_H_

#include <memory>

#include "scheduler/command.h"

namespace parsimony::scheduler {

// `parsimony dpp sketch`: line drawings to cubic curves by Delaunay point
// process (models/dpp/curves.h, thesis 6.3.2).
std::unique_ptr<Command> MakeDppSketchCommand();

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_DPP_SKETCH_COMMAND_H_
