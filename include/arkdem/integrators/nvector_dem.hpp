// The project's own N_Vector: one contiguous array of doubles, operations compiled with -O3 and OpenMP.
// Debian's SUNDIALS is built without optimisation (platform-notes.md): its serial vector costs ~1.4 ns per entry
// and operation against ~0.3 ns for an -O3 loop, and an RK4 step makes ~21 passes over the state.
// Reductions (norms, dot products) sum fixed blocks in a fixed order, so results do not depend on the thread count.
#pragma once
#include <sundials/sundials_nvector.h>

namespace arkdem {

// A new vector of length n owning its data (zero-initialised).
N_Vector make_dem_vector(sunindextype n, SUNContext ctx);
double* dem_vector_data(N_Vector v);
sunindextype dem_vector_length(N_Vector v);

}  // namespace arkdem
