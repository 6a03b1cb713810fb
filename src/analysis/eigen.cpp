#include "arkdem/analysis/eigen.hpp"

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Spectra/MatOp/SparseSymMatProd.h>
#include <Spectra/SymEigsSolver.h>

#include <chrono>
#include <cmath>
#include <vector>

#include "arkdem/contact/contact.hpp"

namespace arkdem {

namespace {
using Mat3 = Eigen::Matrix3d;
Mat3 skew(const Vec3& a) {
  Mat3 s;
  s << 0, -a.z, a.y, a.z, 0, -a.x, -a.y, a.x, 0;
  return s;
}
Eigen::Vector3d ev(const Vec3& a) { return {a.x, a.y, a.z}; }

// Triplets of the stiffness, in mass-scaled coordinates (M^{-1/2} K M^{-1/2}).
class Assembler {
 public:
  Assembler(const DemSystem& sys, bool rot) : sys_(sys), rot_(rot), per_(rot ? 6 : 3) {
    const std::size_t n = sys.state().size();
    index_.assign(n, -1);
    scale_.assign(n * per_, 0.0);
    long next = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!sys.state().active[i] || sys.props().fixed[i]) continue;
      index_[i] = next;
      for (int k = 0; k < 3; ++k) scale_[next * per_ + k] = 1 / std::sqrt(sys.props().mass[i]);
      if (rot_)
        for (int k = 3; k < 6; ++k) scale_[next * per_ + k] = 1 / std::sqrt(sys.props().inertia(i));
      ++next;
    }
    dofs_ = static_cast<std::size_t>(next) * per_;
  }
  std::size_t dofs() const { return dofs_; }

  // Adds B^T D B for the blocks (particle, translation or rotation) listed in `cols`: each column block is a
  // particle's translation (rot = false) or rotation (rot = true) multiplied by a 3x3 matrix.
  struct Col { std::uint32_t particle; bool rotation; Mat3 b; };
  void add(const std::vector<Col>& cols, const Mat3& d) {
    for (const Col& a : cols) {
      const long ia = dof(a);
      if (ia < 0) continue;
      for (const Col& c : cols) {
        const long ic = dof(c);
        if (ic < 0) continue;
        const Mat3 k = a.b.transpose() * d * c.b;
        for (int r = 0; r < 3; ++r)
          for (int s = 0; s < 3; ++s)
            if (k(r, s) != 0) trip_.emplace_back(ia + r, ic + s, k(r, s) * scale_[ia + r] * scale_[ic + s]);
      }
    }
  }
  Eigen::SparseMatrix<double> matrix() const {
    Eigen::SparseMatrix<double> a(static_cast<long>(dofs_), static_cast<long>(dofs_));
    a.setFromTriplets(trip_.begin(), trip_.end());
    return a;
  }

 private:
  long dof(const Col& c) const {
    const long base = index_[c.particle];
    if (base < 0 || (c.rotation && !rot_)) return -1;
    return base * per_ + (c.rotation ? 3 : 0);
  }
  const DemSystem& sys_;
  bool rot_;
  int per_;
  std::vector<long> index_;
  std::vector<double> scale_;
  std::size_t dofs_ = 0;
  std::vector<Eigen::Triplet<double>> trip_;
};

// Normal and tangential stiffness of a contact of interaction `p` at `overlap`.
void contact_stiffness(const PairParams& p, double overlap, double r_eff, bool friction_acts, double& kn, double& kt) {
  const NormalResult nr = MixedNormal::eval(p, overlap, r_eff);
  kn = nr.stiffness;
  kt = friction_acts && p.tangential() ? nr.k_t : 0.0;
}
}  // namespace

EigenReport max_frequency(const DemSystem& sys, std::size_t dense_limit) {
  const auto t0 = std::chrono::steady_clock::now();
  EigenReport rep;
  rep.rotation = sys.rotation() && !sys.scene().simulator.lock_rotation;
  Assembler as(sys, rep.rotation);
  const State& st = sys.state();
  const ParticleProps& pr = sys.props();
  const PairTable& table = sys.pair_table();
  const Mat3 eye = Mat3::Identity();
  const bool friction = sys.rotation();  // the tangential law acts only in rotating scenes
  // Particle contacts.
  const PairList& pairs = sys.pairs();
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    if (!sys.forces().pair_touch[p]) continue;
    const std::uint32_t i = pairs.first[p], j = pairs.second[p];
    const Vec3 d = sys.box().any() ? sys.box().min_image(st.x[i] - st.x[j]) : st.x[i] - st.x[j];
    const double dist = norm(d), rsum = pr.radius[i] + pr.radius[j];
    const Vec3 n = d * (1 / dist);
    const double overlap = rsum - dist, r_eff = pr.radius[i] * pr.radius[j] / rsum;
    double kn, kt;
    contact_stiffness(table.at(pr.material[i], pr.material[j]), overlap, r_eff, friction, kn, kt);
    const Eigen::Vector3d ne = ev(n);
    const Mat3 dm = kn * ne * ne.transpose() + kt * (eye - ne * ne.transpose());
    const Vec3 ai = arm_of_first(pr.radius[i], overlap, n), aj = arm_of_second(pr.radius[j], overlap, n);
    as.add({{i, false, eye}, {i, true, -skew(ai)}, {j, false, -eye}, {j, true, skew(aj)}}, dm);
    ++rep.contacts;
  }
  // Wall contacts.
  const PairList& walls = sys.wall_pairs();
  for (std::size_t q = 0; q < walls.size(); ++q) {
    if (!sys.forces().wall_touch[q]) continue;
    const std::uint32_t i = walls.first[q];
    const PlaneWall& w = sys.scene().walls[walls.second[q]];
    const double dist = dot(st.x[i] - w.point, w.normal);
    const double overlap = pr.radius[i] - dist;
    double kn, kt;
    contact_stiffness(table.at(pr.material[i], w.material), overlap, pr.radius[i], friction, kn, kt);
    const Eigen::Vector3d ne = ev(w.normal);
    const Mat3 dm = kn * ne * ne.transpose() + kt * (eye - ne * ne.transpose());
    as.add({{i, false, eye}, {i, true, -skew(-dist * w.normal)}}, dm);
    ++rep.wall_contacts;
  }
  // Bonds.
  for (std::size_t b = 0; b < sys.bond_params().size(); ++b) {
    if (sys.bond_status()[b] != DemSystem::BondStatus::Intact) continue;
    const BondEnds& bd = sys.bond_ends()[b];  // memory positions
    const BondParams& bp = sys.bond_params()[b];
    const Vec3 d = sys.box().any() ? sys.box().min_image(st.x[bd.j] - st.x[bd.i]) : st.x[bd.j] - st.x[bd.i];
    const double len = norm(d);
    const Vec3 n = d * (1 / len);
    const Eigen::Vector3d ne = ev(n);
    const Mat3 nn = ne * ne.transpose();
    const Mat3 half = (0.5 * len) * skew(n);
    as.add({{bd.i, false, -eye}, {bd.i, true, half}, {bd.j, false, eye}, {bd.j, true, half}},
           bp.k_n * nn + bp.k_t * (eye - nn));
    as.add({{bd.i, true, -eye}, {bd.j, true, eye}}, bp.k_tw * nn + bp.k_b * (eye - nn));
    ++rep.bonds;
  }
  rep.dofs = as.dofs();
  const Eigen::SparseMatrix<double> a = as.matrix();
  if (a.nonZeros() == 0) {
    rep.solver = "none (no closed contact or intact bond: w_max = 0)";
  } else {
    double lambda = 0;
    if (rep.dofs <= dense_limit) {
      const Eigen::MatrixXd dense(a);
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(dense, Eigen::EigenvaluesOnly);
      lambda = es.eigenvalues().maxCoeff();
      rep.solver = "dense (Eigen SelfAdjointEigenSolver)";
    } else {
      Spectra::SparseSymMatProd<double> op(a);
      const long ncv = std::min<long>(static_cast<long>(rep.dofs), 40);
      Spectra::SymEigsSolver<Spectra::SparseSymMatProd<double>> es(op, 1, ncv);
      es.init();
      es.compute(Spectra::SortRule::LargestAlge, 2000, 1e-10);
      if (es.info() != Spectra::CompInfo::Successful)
        throw std::runtime_error("Spectra's Lanczos iteration did not converge for the largest eigenvalue");
      lambda = es.eigenvalues()(0);
      rep.solver = "Lanczos (Spectra SymEigsSolver)";
    }
    rep.omega_max = std::sqrt(std::max(lambda, 0.0));
  }
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace arkdem
