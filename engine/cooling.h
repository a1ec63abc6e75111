// Temperature schedules for simulated annealing and for cooling a whole
// tempering ladder.
#ifndef PARSIMONY_ENGINE_COOLING_H_
#define PARSIMONY_ENGINE_COOLING_H_

#include <cstdint>

#include "engine/status.h"

namespace parsimony {

struct CoolingOptions {
  enum class Schedule {
    kConstant,     // sampling at fixed temperatures, no annealing
    kGeometric,    // T_k = T_0 * C^k (thesis 4.2: C = 0.999^(1/|V|))
    kLogarithmic,  // T_k = T_0 / (1 + c * ln(1 + k)), slow, classical
  };
  Schedule schedule = Schedule::kGeometric;
  // C, the factor applied per proposal of one chain; in (0, 1].
  double rate = 0.999;
  // c of the logarithmic schedule; > 0.
  double log_scale = 1.0;
  // T_end: a run stops once its coldest temperature is below this; > 0.
  // Ignored by kConstant.
  double final_temperature = 1e-3;

  Status Check() const;
};

// Factor f_k = T_k / T_0 after k proposals of one chain.
double CoolingFactor(const CoolingOptions& options, int64_t k);

// Rate C that takes T_0 to `final_temperature` in exactly `steps` proposals,
// for callers that size a run by its budget.
double GeometricRateForSteps(double initial_temperature,
                             double final_temperature, int64_t steps);

}  // namespace parsimony

#endif  // PARSIMONY_ENGINE_COOLING_H_
