#ifndef PARSIMONY_SCHEDULER_DPP_CONTOUR_COMMAND_H_
#define PARSIMONY_SCHEDULER_DPP_CONTOUR_COMMAND_H_

#include <memory>

#include "scheduler/command.h"

namespace parsimony::scheduler {

// `parsimony dpp contour`: an object's outline as closed polygons from
// scribbles (models/dpp/contour.h, thesis 6.3.3).
std::unique_ptr<Command> MakeDppContourCommand();

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_DPP_CONTOUR_COMMAND_H_
