// The work of the external field (acceleration g) on a particle of mass m over a displacement dx: m g . dx. Booked
// as the particles move (velocity Verlet's drift, an RK step), so that the energy balance needs no initial positions.
// T = double, or a pack (four particles at once in the AVX2 kick).
#pragma once
#include "arkdem/vec3.hpp"

namespace arkdem {

template <class T>
ARKDEM_INLINE T field_work(T mass, const Vec3T<T>& g, const Vec3T<T>& dx) { return mass * dot(g, dx); }

}  // namespace arkdem
