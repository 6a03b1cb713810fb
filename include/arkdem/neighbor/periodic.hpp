// Periodic axes of the simulation domain: minimum-image separations and wrapping into [lo, lo + length).
#pragma once
#include <cmath>

#include "arkdem/vec3.hpp"

namespace arkdem {

struct PeriodicBox {
  bool periodic[3] = {false, false, false};
  Vec3 lo, length;
  bool any() const { return periodic[0] || periodic[1] || periodic[2]; }
  // The separation a - b reduced to its nearest image on the periodic axes.
  Vec3 min_image(Vec3 d) const {
    for (int k = 0; k < 3; ++k)
      if (periodic[k]) d[k] -= length[k] * std::nearbyint(d[k] / length[k]);
    return d;
  }
  // Wraps x into the box on the periodic axes; returns the shift that was added.
  Vec3 wrap(Vec3& x) const {
    Vec3 shift;
    for (int k = 0; k < 3; ++k) {
      if (!periodic[k]) continue;
      const double s = -length[k] * std::floor((x[k] - lo[k]) / length[k]);
      x[k] += s;
      if (x[k] >= lo[k] + length[k]) { x[k] -= length[k]; shift[k] -= length[k]; }  // round-off at the upper face
      shift[k] += s;
    }
    return shift;
  }
};

}  // namespace arkdem
