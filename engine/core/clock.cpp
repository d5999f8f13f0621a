#include "core/clock.h"

#include <cmath>

namespace tg {

double StageStats::stddev_s() const {
  if (count < 2) return 0.0;
  const double n = static_cast<double>(count);
  const double var = (total_sq_s - total_s * total_s / n) / (n - 1.0);
  return var > 0.0 ? std::sqrt(var) : 0.0;
}

}  // namespace tg
