#ifndef PARSIMONY_SCHEDULER_DPP_COMMAND_H_
#define PARSIMONY_SCHEDULER_DPP_COMMAND_H_

#include <memory>

#include "io/dpp_format.h"
#include "models/dpp/compression.h"
#include "scheduler/command.h"

namespace parsimony::scheduler {

std::unique_ptr<Command> MakeDppCompressCommand();
std::unique_ptr<Command> MakeDppDecompressCommand();

// The points of a .dpp file as the model renders them (colours in [0, 1],
// BGR; `*gray` when every point is gray, then the first channel alone).
models::dpp::CompressedImage FromPointImage(const io::PointImage& in, bool* gray);

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_DPP_COMMAND_H_
