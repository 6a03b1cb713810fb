#include "arkdem/integrators/nvector_dem.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace arkdem {

namespace {

struct Content {
  sunindextype n;
  double* data;
};

inline Content* C(N_Vector v) { return static_cast<Content*>(v->content); }
inline double* D(N_Vector v) { return C(v)->data; }
inline sunindextype L(N_Vector v) { return C(v)->n; }

constexpr sunindextype kParallel = 4096;  // shorter vectors: one thread
constexpr sunindextype kBlock = 4096;     // reduction block (fixed, so sums are thread-count independent)

// Sum of f(i) over [0, n) in fixed blocks, blocks added in order.
template <class F>
double block_sum(sunindextype n, F f) {
  const sunindextype nb = (n + kBlock - 1) / kBlock;
  if (nb <= 1) {
    double s = 0;
    for (sunindextype i = 0; i < n; ++i) s += f(i);
    return s;
  }
  // Reused between calls (no allocation per reduction once grown). The calling thread's buffer is bound to a
  // reference first: inside the parallel region every thread must write that one, not its own thread_local.
  thread_local std::vector<double> buffer;
  buffer.resize(nb);
  std::vector<double>& part = buffer;
#pragma omp parallel for schedule(static) if (n >= kParallel)
  for (sunindextype b = 0; b < nb; ++b) {
    double s = 0;
    const sunindextype e = std::min(n, (b + 1) * kBlock);
    for (sunindextype i = b * kBlock; i < e; ++i) s += f(i);
    part[b] = s;
  }
  double s = 0;
  for (double p : part) s += p;
  return s;
}

template <class F>
double block_max(sunindextype n, F f) {  // max is order-independent
  double m = 0;
#pragma omp parallel for reduction(max : m) schedule(static) if (n >= kParallel)
  for (sunindextype i = 0; i < n; ++i) m = std::max(m, f(i));
  return m;
}

N_Vector_ID get_id(N_Vector) { return SUNDIALS_NVEC_CUSTOM; }

N_Vector clone_empty(N_Vector w) {
  N_Vector v = N_VNewEmpty(w->sunctx);
  if (!v) return nullptr;
  N_VCopyOps(w, v);
  v->content = new Content{L(w), nullptr};
  return v;
}
N_Vector clone(N_Vector w) {
  N_Vector v = clone_empty(w);
  if (!v) return nullptr;
  C(v)->data = static_cast<double*>(std::calloc(std::max<sunindextype>(1, L(w)), sizeof(double)));
  return v;
}
void destroy(N_Vector v) {
  if (!v) return;
  if (v->content) {
    std::free(C(v)->data);
    delete C(v);
    v->content = nullptr;
  }
  N_VFreeEmpty(v);
}
void space(N_Vector v, sunindextype* lrw, sunindextype* liw) { *lrw = L(v); *liw = 2; }
double* get_array(N_Vector v) { return D(v); }
void set_array(double* p, N_Vector v) { C(v)->data = p; }
sunindextype get_length(N_Vector v) { return L(v); }

void linear_sum(double a, N_Vector x, double b, N_Vector y, N_Vector z) {
  const sunindextype n = L(x);
  const double *xd = D(x), *yd = D(y);
  double* zd = D(z);
#pragma omp parallel for schedule(static) if (n >= kParallel)
  for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + b * yd[i];
}
void constant(double c, N_Vector z) {
  const sunindextype n = L(z);
  double* zd = D(z);
#pragma omp parallel for schedule(static) if (n >= kParallel)
  for (sunindextype i = 0; i < n; ++i) zd[i] = c;
}
void prod(N_Vector x, N_Vector y, N_Vector z) {
  const sunindextype n = L(x);
  const double *xd = D(x), *yd = D(y);
  double* zd = D(z);
#pragma omp parallel for schedule(static) if (n >= kParallel)
  for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] * yd[i];
}
void div(N_Vector x, N_Vector y, N_Vector z) {
  const sunindextype n = L(x);
  const double *xd = D(x), *yd = D(y);
  double* zd = D(z);
#pragma omp parallel for schedule(static) if (n >= kParallel)
  for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] / yd[i];
}
void scale(double c, N_Vector x, N_Vector z) {
  const sunindextype n = L(x);
  const double* xd = D(x);
  double* zd = D(z);
#pragma omp parallel for schedule(static) if (n >= kParallel)
  for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
}
void abs_(N_Vector x, N_Vector z) {
  const sunindextype n = L(x);
  const double* xd = D(x);
  double* zd = D(z);
#pragma omp parallel for schedule(static) if (n >= kParallel)
  for (sunindextype i = 0; i < n; ++i) zd[i] = std::fabs(xd[i]);
}
void inv(N_Vector x, N_Vector z) {
  const sunindextype n = L(x);
  const double* xd = D(x);
  double* zd = D(z);
#pragma omp parallel for schedule(static) if (n >= kParallel)
  for (sunindextype i = 0; i < n; ++i) zd[i] = 1.0 / xd[i];
}
void add_const(N_Vector x, double b, N_Vector z) {
  const sunindextype n = L(x);
  const double* xd = D(x);
  double* zd = D(z);
#pragma omp parallel for schedule(static) if (n >= kParallel)
  for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] + b;
}
double dot_prod(N_Vector x, N_Vector y) {
  const double *xd = D(x), *yd = D(y);
  return block_sum(L(x), [=](sunindextype i) { return xd[i] * yd[i]; });
}
double max_norm(N_Vector x) {
  const double* xd = D(x);
  return block_max(L(x), [=](sunindextype i) { return std::fabs(xd[i]); });
}
double wsqr_sum(N_Vector x, N_Vector w) {
  const double *xd = D(x), *wd = D(w);
  return block_sum(L(x), [=](sunindextype i) { const double p = xd[i] * wd[i]; return p * p; });
}
double wrms_norm(N_Vector x, N_Vector w) { return std::sqrt(wsqr_sum(x, w) / static_cast<double>(L(x))); }
double wsqr_sum_mask(N_Vector x, N_Vector w, N_Vector id) {
  const double *xd = D(x), *wd = D(w), *md = D(id);
  return block_sum(L(x), [=](sunindextype i) { const double p = xd[i] * wd[i]; return md[i] > 0 ? p * p : 0.0; });
}
double wrms_norm_mask(N_Vector x, N_Vector w, N_Vector id) {
  return std::sqrt(wsqr_sum_mask(x, w, id) / static_cast<double>(L(x)));
}
double min_(N_Vector x) {
  const sunindextype n = L(x);
  const double* xd = D(x);
  double m = n ? xd[0] : 0.0;
#pragma omp parallel for reduction(min : m) schedule(static) if (n >= kParallel)
  for (sunindextype i = 0; i < n; ++i) m = std::min(m, xd[i]);
  return m;
}
double wl2_norm(N_Vector x, N_Vector w) { return std::sqrt(wsqr_sum(x, w)); }
double l1_norm(N_Vector x) {
  const double* xd = D(x);
  return block_sum(L(x), [=](sunindextype i) { return std::fabs(xd[i]); });
}
void compare(double c, N_Vector x, N_Vector z) {
  const sunindextype n = L(x);
  const double* xd = D(x);
  double* zd = D(z);
#pragma omp parallel for schedule(static) if (n >= kParallel)
  for (sunindextype i = 0; i < n; ++i) zd[i] = std::fabs(xd[i]) >= c ? 1.0 : 0.0;
}
booleantype inv_test(N_Vector x, N_Vector z) {
  const sunindextype n = L(x);
  const double* xd = D(x);
  double* zd = D(z);
  int ok = 1;
#pragma omp parallel for reduction(min : ok) schedule(static) if (n >= kParallel)
  for (sunindextype i = 0; i < n; ++i) {
    if (xd[i] == 0.0) ok = 0; else zd[i] = 1.0 / xd[i];
  }
  return ok ? SUNTRUE : SUNFALSE;
}
booleantype constr_mask(N_Vector c, N_Vector x, N_Vector m) {
  const sunindextype n = L(x);
  const double *cd = D(c), *xd = D(x);
  double* md = D(m);
  bool ok = true;
  for (sunindextype i = 0; i < n; ++i) {
    md[i] = 0;
    if (cd[i] == 0) continue;
    const bool bad = (std::fabs(cd[i]) > 1.5 && xd[i] * cd[i] <= 0) || (std::fabs(cd[i]) > 0.5 && xd[i] * cd[i] < 0);
    if (bad) { ok = false; md[i] = 1; }
  }
  return ok ? SUNTRUE : SUNFALSE;
}
double min_quotient(N_Vector num, N_Vector den) {
  const sunindextype n = L(num);
  const double *a = D(num), *b = D(den);
  double m = 1e300;  // BIG_REAL in SUNDIALS
  for (sunindextype i = 0; i < n; ++i)
    if (b[i] != 0) m = std::min(m, a[i] / b[i]);
  return m;
}

// Fused operations (ERKStep's stage and solution updates use these).
int linear_combination(int nv_in, double* c_in, N_Vector* x_in, N_Vector z) {
  const sunindextype n = L(z);
  double* zd = D(z);
  // ERKStep passes every coefficient of a stage row, zeros included (classic RK4: 6 of its 10 stage terms are
  // zero); skipping them saves whole passes over the state. ARKODE's arrays are left untouched (it reuses them);
  // the kept terms go to stack arrays (no allocation), or to a heap copy beyond 64 terms (no table has that many).
  double c_stack[64];
  N_Vector x_stack[64];
  std::vector<double> c_heap;
  std::vector<N_Vector> x_heap;
  double* c = c_stack;
  N_Vector* x = x_stack;
  if (nv_in > 64) { c_heap.resize(nv_in); x_heap.resize(nv_in); c = c_heap.data(); x = x_heap.data(); }
  int nv = 0;
  for (int k = 0; k < nv_in; ++k)
    if (c_in[k] != 0.0 || x_in[k] == z) { c[nv] = c_in[k]; x[nv] = x_in[k]; ++nv; }
  if (nv == 0) { c[0] = 0.0; x[0] = x_in[0]; nv = 1; }
  // One pass over up to 16 inputs (z may be one of them: each entry is read before it is written).
  // Longer combinations (only the 13-stage Fehlberg table) accumulate in a scratch array first.
  constexpr int kMax = 16;
  thread_local std::vector<double> scratch;
  double* out = zd;
  if (nv > kMax) { scratch.assign(n, 0.0); out = scratch.data(); }
  for (int k0 = 0; k0 < nv; k0 += kMax) {
    const int m = std::min(nv - k0, kMax);
    const double* xs[kMax];
    double cs[kMax];
    for (int k = 0; k < m; ++k) { xs[k] = D(x[k0 + k]); cs[k] = c[k0 + k]; }
    const bool accumulate = nv > kMax;
#pragma omp parallel for schedule(static) if (n >= kParallel)
    for (sunindextype i = 0; i < n; ++i) {
      double s = 0;
      for (int k = 0; k < m; ++k) s += cs[k] * xs[k][i];
      out[i] = accumulate ? out[i] + s : s;
    }
  }
  if (nv > kMax) std::memcpy(zd, out, sizeof(double) * n);
  return 0;
}
int scale_add_multi(int nv, double* a, N_Vector x, N_Vector* y, N_Vector* z) {
  const sunindextype n = L(x);
  const double* xd = D(x);
  for (int k = 0; k < nv; ++k) {
    const double* yd = D(y[k]);
    double* zd = D(z[k]);
    const double ak = a[k];
#pragma omp parallel for schedule(static) if (n >= kParallel)
    for (sunindextype i = 0; i < n; ++i) zd[i] = ak * xd[i] + yd[i];
  }
  return 0;
}
int dot_prod_multi(int nv, N_Vector x, N_Vector* y, double* d) {
  for (int k = 0; k < nv; ++k) d[k] = dot_prod(x, y[k]);
  return 0;
}

}  // namespace

N_Vector make_dem_vector(sunindextype n, SUNContext ctx) {
  N_Vector v = N_VNewEmpty(ctx);
  if (!v) return nullptr;
  N_Vector_Ops o = v->ops;
  o->nvgetvectorid = get_id;
  o->nvclone = clone;
  o->nvcloneempty = clone_empty;
  o->nvdestroy = destroy;
  o->nvspace = space;
  o->nvgetarraypointer = get_array;
  o->nvsetarraypointer = set_array;
  o->nvgetlength = get_length;
  o->nvlinearsum = linear_sum;
  o->nvconst = constant;
  o->nvprod = prod;
  o->nvdiv = div;
  o->nvscale = scale;
  o->nvabs = abs_;
  o->nvinv = inv;
  o->nvaddconst = add_const;
  o->nvdotprod = dot_prod;
  o->nvmaxnorm = max_norm;
  o->nvwrmsnorm = wrms_norm;
  o->nvwrmsnormmask = wrms_norm_mask;
  o->nvmin = min_;
  o->nvwl2norm = wl2_norm;
  o->nvl1norm = l1_norm;
  o->nvcompare = compare;
  o->nvinvtest = inv_test;
  o->nvconstrmask = constr_mask;
  o->nvminquotient = min_quotient;
  o->nvlinearcombination = linear_combination;
  o->nvscaleaddmulti = scale_add_multi;
  o->nvdotprodmulti = dot_prod_multi;
  o->nvdotprodlocal = dot_prod;
  o->nvmaxnormlocal = max_norm;
  o->nvminlocal = min_;
  o->nvl1normlocal = l1_norm;
  o->nvinvtestlocal = inv_test;
  o->nvconstrmasklocal = constr_mask;
  o->nvminquotientlocal = min_quotient;
  o->nvwsqrsumlocal = wsqr_sum;
  o->nvwsqrsummasklocal = wsqr_sum_mask;
  v->content = new Content{n, static_cast<double*>(std::calloc(std::max<sunindextype>(1, n), sizeof(double)))};
  return v;
}

double* dem_vector_data(N_Vector v) { return N_VGetArrayPointer(v); }
sunindextype dem_vector_length(N_Vector v) { return N_VGetLength(v); }

}  // namespace arkdem
