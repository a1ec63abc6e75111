// Image comparison used by tests to judge renders and reconstructions: the
// same SSIM and PSNR the reports give (io/image_metrics.h).
#ifndef PARSIMONY_TESTS_SUPPORT_METRICS_H_
#define PARSIMONY_TESTS_SUPPORT_METRICS_H_

#include "io/image_metrics.h"

namespace parsimony::testing {

using io::Psnr;
using io::Ssim;

}  // namespace parsimony::testing

#endif  // PARSIMONY_TESTS_SUPPORT_METRICS_H_
