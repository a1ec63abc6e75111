#include "engine/cooling.h"

#include <cmath>
#include <sstream>

namespace parsimony {

Status CoolingOptions::Check() const {
  std::ostringstream err;
  if (!(rate > 0 && rate <= 1)) {
    err << "CoolingOptions.rate = " << rate << " must be in (0, 1]";
  } else if (!(log_scale > 0)) {
    err << "CoolingOptions.log_scale = " << log_scale << " must be > 0";
  } else if (!(final_temperature > 0)) {
    err << "CoolingOptions.final_temperature = " << final_temperature
        << " must be > 0";
  } else {
    return Status::Ok();
  }
  return InvalidArgument(err.str());
}

double CoolingFactor(const CoolingOptions& options, int64_t k) {
  switch (options.schedule) {
    case CoolingOptions::Schedule::kConstant:
      return 1.0;
    case CoolingOptions::Schedule::kGeometric:
      // pow rather than repeated products: the same k gives the same factor
      // however the run was split into rounds.
      return std::pow(options.rate, static_cast<double>(k));
    case CoolingOptions::Schedule::kLogarithmic:
      return 1.0 / (1.0 + options.log_scale * std::log1p(static_cast<double>(k)));
  }
  return 1.0;
}

double GeometricRateForSteps(double initial_temperature,
                             double final_temperature, int64_t steps) {
  CHECK_GT(initial_temperature, 0);
  CHECK_GT(final_temperature, 0);
  CHECK_GT(steps, 0);
  return std::exp(std::log(final_temperature / initial_temperature) /
                  static_cast<double>(steps));
}

}  // namespace parsimony
