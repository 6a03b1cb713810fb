#include "arkdem/scene_json.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <set>
#include <sstream>

#include "arkdem/integrators/methods.hpp"
#include "arkdem/neighbor/cell_grid.hpp"
#include "arkdem/timestep.hpp"

namespace arkdem {

namespace {

using json = nlohmann::json;

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string nearest(const std::string& word, const std::vector<std::string>& options) {
  std::string best;
  std::size_t best_d = std::string::npos;
  for (const auto& o : options) {
    const std::size_t d = edit_distance(word, o);
    if (d < best_d) { best_d = d; best = o; }
  }
  return best;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + ("'" + v[i] + "'");
  return s;
}

std::string fmt(double x) {
  std::ostringstream o;
  o.precision(6);
  o << x;
  return o.str();
}

// A JSON value with its path, so that every rule can name where it was broken.
class Node {
 public:
  Node(const json& j, std::string path, const std::string& origin) : j_(j), path_(std::move(path)), origin_(origin) {}

  [[noreturn]] void fail(const std::string& rule) const {
    throw SceneError(origin_ + ": " + (path_.empty() ? "(top level)" : path_) + ": " + rule);
  }
  const std::string& path() const { return path_; }
  const json& raw() const { return j_; }

  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  bool has(const std::string& key) const { return j_.is_object() && j_.contains(key); }
  Node operator[](const std::string& key) const {
    if (!has(key)) Node(j_, key_path(key), origin_).fail("is required");
    return Node(j_.at(key), key_path(key), origin_);
  }
  Node at(std::size_t k) const { return Node(j_.at(k), path_ + "[" + std::to_string(k) + "]", origin_); }

  void object(const std::vector<std::string>& allowed) const {
    if (!j_.is_object()) fail("must be an object, got " + type_name());
    for (auto it = j_.begin(); it != j_.end(); ++it) {
      if (std::find(allowed.begin(), allowed.end(), it.key()) == allowed.end())
        Node(it.value(), key_path(it.key()), origin_)
            .fail("unknown key (did you mean '" + nearest(it.key(), allowed) + "'? allowed: " + join(allowed) + ")");
    }
  }
  std::size_t array(std::size_t min_size = 0) const {
    if (!j_.is_array()) fail("must be an array, got " + type_name());
    if (j_.size() < min_size) fail("must have at least " + std::to_string(min_size) + " element(s)");
    return j_.size();
  }
  double number() const {
    if (!j_.is_number()) fail("must be a number, got " + type_name());
    const double x = j_.get<double>();
    if (!std::isfinite(x)) fail("must be a finite number");
    return x;
  }
  double positive() const {
    const double x = number();
    if (!(x > 0)) fail("must be > 0, got " + fmt(x));
    return x;
  }
  double non_negative() const {
    const double x = number();
    if (!(x >= 0)) fail("must be >= 0, got " + fmt(x));
    return x;
  }
  long integer(long min_value) const {
    if (!j_.is_number_integer()) fail("must be an integer, got " + type_name());
    const long v = j_.get<long>();
    if (v < min_value) fail("must be >= " + std::to_string(min_value) + ", got " + std::to_string(v));
    return v;
  }
  bool boolean() const {
    if (!j_.is_boolean()) fail("must be true or false, got " + type_name());
    return j_.get<bool>();
  }
  std::string string() const {
    if (!j_.is_string()) fail("must be a string, got " + type_name());
    return j_.get<std::string>();
  }
  std::string one_of(const std::vector<std::string>& options) const {
    const std::string s = string();
    if (std::find(options.begin(), options.end(), s) == options.end())
      fail("'" + s + "' is not one of " + join(options) + " (did you mean '" + nearest(s, options) + "'?)");
    return s;
  }
  Vec3 vec3() const {
    if (!j_.is_array() || j_.size() != 3) fail("must be an array of 3 numbers");
    return {at(0).number(), at(1).number(), at(2).number()};
  }

  double number_or(const std::string& key, double dflt) const { return has(key) ? (*this)[key].number() : dflt; }
  double non_negative_or(const std::string& key, double dflt) const {
    return has(key) ? (*this)[key].non_negative() : dflt;
  }
  Vec3 vec3_or(const std::string& key, Vec3 dflt) const { return has(key) ? (*this)[key].vec3() : dflt; }

 private:
  std::string type_name() const {
    if (j_.is_boolean()) return "a boolean";
    if (j_.is_number()) return "a number";
    if (j_.is_string()) return "a string";
    if (j_.is_array()) return "an array";
    if (j_.is_object()) return "an object";
    return "null";
  }
  const json& j_;
  std::string path_;
  const std::string& origin_;
};

struct Parser {
  const std::string& origin;
  Scene scene;
  std::map<std::string, int> material_index;
  std::vector<std::string> particle_path;  // for messages

  int material_ref(const Node& n, bool allow_rigid) const {
    const std::string name = n.string();
    if (name == "rigid") {
      if (!allow_rigid) n.fail("'rigid' is a wall material; particles need an ordinary material");
      return kRigidMaterial;
    }
    auto it = material_index.find(name);
    if (it == material_index.end()) {
      std::vector<std::string> names;
      for (auto& [k, v] : material_index) names.push_back(k);
      if (allow_rigid) names.push_back("rigid");
      n.fail("unknown material '" + name + "' (did you mean '" + nearest(name, names) + "'?)");
    }
    return it->second;
  }

  void materials(const Node& root) {
    const Node list = root["materials"];
    const std::size_t n = list.array(1);
    for (std::size_t k = 0; k < n; ++k) {
      const Node m = list.at(k);
      m.object({"name", "density", "youngs_modulus", "poisson_ratio"});
      Material mat;
      mat.name = m["name"].string();
      if (mat.name == "rigid") m["name"].fail("'rigid' is the built-in wall material and cannot be redefined");
      if (mat.name.empty()) m["name"].fail("must not be empty");
      if (material_index.count(mat.name)) m["name"].fail("duplicate material name '" + mat.name + "'");
      mat.density = m["density"].positive();
      mat.youngs_modulus = m["youngs_modulus"].positive();
      mat.poisson_ratio = m["poisson_ratio"].number();
      if (!(mat.poisson_ratio > -1.0 && mat.poisson_ratio < 0.5))
        m["poisson_ratio"].fail("must lie in (-1, 0.5), got " + fmt(mat.poisson_ratio));
      material_index[mat.name] = static_cast<int>(scene.materials.size());
      scene.materials.push_back(mat);
    }
  }

  void interactions(const Node& root) {
    const Node list = root["interactions"];
    const std::size_t n = list.array(1);
    std::set<std::pair<int, int>> seen;
    for (std::size_t k = 0; k < n; ++k) {
      const Node in = list.at(k);
      Interaction it;
      const std::string model = in["model"].one_of({"hertz_mindlin", "linear"});
      it.model = model == "linear" ? ContactModel::Linear : ContactModel::HertzMindlin;
      std::vector<std::string> keys{"materials", "model", "restitution", "sliding_friction", "rolling_friction", "damping",
                                    "tensile_cutoff"};
      if (it.model == ContactModel::Linear) { keys.push_back("normal_stiffness"); keys.push_back("tangential_stiffness"); }
      in.object(keys);
      const Node mats = in["materials"];
      if (!mats.raw().is_array() || mats.raw().size() != 2) mats.fail("must be an array of two material names");
      it.material_a = material_ref(mats.at(0), true);
      it.material_b = material_ref(mats.at(1), true);
      if (it.material_a == kRigidMaterial && it.material_b == kRigidMaterial)
        mats.fail("two rigid bodies never interact; at least one material must be a particle material");
      const auto key = std::minmax(it.material_a, it.material_b);
      if (!seen.insert(key).second)
        mats.fail("duplicate interaction for the pair ('" + scene.material_name(key.first) + "', '" +
                  scene.material_name(key.second) + "')");
      it.restitution = in["restitution"].number();
      if (!(it.restitution > 0 && it.restitution <= 1))
        in["restitution"].fail("must lie in (0, 1], got " + fmt(it.restitution));
      it.sliding_friction = in.non_negative_or("sliding_friction", 0.0);
      it.rolling_friction = in.non_negative_or("rolling_friction", 0.0);
      if (in.has("damping"))
        it.damping = in["damping"].one_of({"calibrated", "musen"}) == "musen" ? DampingModel::Musen
                                                                             : DampingModel::Calibrated;
      if (in.has("tensile_cutoff")) it.tensile_cutoff = in["tensile_cutoff"].boolean();
      if (it.model == ContactModel::Linear) {
        it.normal_stiffness = in["normal_stiffness"].positive();
        it.tangential_stiffness = in.non_negative_or("tangential_stiffness", 0.0);
        if (it.sliding_friction > 0 && it.tangential_stiffness <= 0)
          in["tangential_stiffness"].fail("must be > 0 when sliding_friction > 0 (the tangential spring carries friction)");
      }
      scene.interactions.push_back(it);
    }
  }

  void add_particle(const Particle& p, std::string path) {
    scene.particles.push_back(p);
    particle_path.push_back(std::move(path));
  }

  void particles(const Node& root) {
    if (!root.has("particles")) return;
    const Node list = root["particles"];
    const std::size_t n = list.array();
    for (std::size_t k = 0; k < n; ++k) {
      const Node pn = list.at(k);
      pn.object({"position", "velocity", "angular_velocity", "radius", "material", "fixed", "force"});
      Particle p;
      p.position = pn["position"].vec3();
      p.velocity = pn.vec3_or("velocity", {});
      p.angular_velocity = pn.vec3_or("angular_velocity", {});
      p.force = pn.vec3_or("force", {});
      p.fixed = pn.has("fixed") && pn["fixed"].boolean();
      if (p.fixed && (norm(p.velocity) > 0 || norm(p.angular_velocity) > 0))
        pn["fixed"].fail("a fixed particle cannot have a velocity or angular velocity");
      p.radius = pn["radius"].positive();
      p.material = material_ref(pn["material"], false);
      add_particle(p, pn.path());
    }
  }

  void generators(const Node& root) {
    if (!root.has("generators")) return;
    const Node list = root["generators"];
    const std::size_t n = list.array();
    for (std::size_t k = 0; k < n; ++k) {
      const Node g = list.at(k);
      if (!g.raw().is_object()) g.fail("must be an object");
      const std::size_t start = scene.particles.size();
      const std::string type = g["type"].one_of({"lattice", "file", "beam", "agglomerate"});
      if (type == "file") from_file(g);
      else if (type == "beam") beam(g);
      else if (type == "agglomerate") lattice(g, true);
      else lattice(g);
      if (g.has("bond")) bond_generated(g["bond"], start, scene.particles.size());
    }
  }

  // Bond properties shared by explicit bonds and generators; `diameter` or `diameter_ratio` (x the smaller
  // particle diameter of the pair) when `ratio_allowed`.
  struct BondSpec {
    int material = 0;
    double diameter = 0, diameter_ratio = 0;
    double tensile = std::numeric_limits<double>::infinity(), shear = std::numeric_limits<double>::infinity();
    double damping = 0;
  };
  BondSpec bond_spec(const Node& b, bool ratio_allowed) {
    BondSpec spec;
    spec.material = material_ref(b["material"], false);
    if (ratio_allowed && b.has("diameter_ratio")) {
      if (b.has("diameter")) b["diameter"].fail("give either 'diameter' or 'diameter_ratio', not both");
      spec.diameter_ratio = b["diameter_ratio"].positive();
    } else {
      spec.diameter = b["diameter"].positive();
    }
    if (b.has("tensile_strength")) spec.tensile = b["tensile_strength"].positive();
    if (b.has("shear_strength")) spec.shear = b["shear_strength"].positive();
    if (b.has("damping_ratio")) {
      spec.damping = b["damping_ratio"].non_negative();
      if (spec.damping >= 1) b["damping_ratio"].fail("must be < 1 (underdamped), got " + fmt(spec.damping));
    }
    return spec;
  }
  void add_bond(std::uint32_t i, std::uint32_t j, const BondSpec& spec) {
    Bond bd;
    bd.i = std::min(i, j); bd.j = std::max(i, j);
    bd.material = spec.material;
    bd.diameter = spec.diameter > 0 ? spec.diameter
                                    : spec.diameter_ratio * 2 * std::min(scene.particles[i].radius, scene.particles[j].radius);
    bd.tensile_strength = spec.tensile;
    bd.shear_strength = spec.shear;
    bd.damping_ratio = spec.damping;
    scene.bonds.push_back(bd);
  }

  // A generator's "bond": bonds every pair of its particles whose surfaces are at most `max_gap` apart.
  void bond_generated(const Node& b, std::size_t first, std::size_t last) {
    b.object({"material", "diameter", "diameter_ratio", "tensile_strength", "shear_strength", "damping_ratio", "max_gap"});
    const BondSpec spec = bond_spec(b, true);
    std::vector<Vec3> x;
    std::vector<double> r;
    double rmin = 1e300;
    for (std::size_t k = first; k < last; ++k) {
      x.push_back(scene.particles[k].position);
      r.push_back(scene.particles[k].radius);
      rmin = std::min(rmin, scene.particles[k].radius);
    }
    const double gap = b.has("max_gap") ? b["max_gap"].non_negative() : 1e-6 * rmin;
    PairList pairs;
    build_pairs_cell_grid(x, r, std::vector<std::uint8_t>(x.size(), 1), gap, pairs);
    std::size_t made = 0;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const auto i = pairs.first[p], j = pairs.second[p];
      if (norm(x[i] - x[j]) <= r[i] + r[j] + gap) {
        add_bond(static_cast<std::uint32_t>(first + i), static_cast<std::uint32_t>(first + j), spec);
        ++made;
      }
    }
    if (made == 0) b.fail("no two particles of this generator are within max_gap (" + fmt(gap) + " m): no bond made");
  }

  // Top-level "bonds": [{"particles": [i, j], ...}]
  void bonds(const Node& root) {
    if (!root.has("bonds")) return;
    const Node list = root["bonds"];
    const std::size_t n = list.array();
    for (std::size_t k = 0; k < n; ++k) {
      const Node b = list.at(k);
      b.object({"particles", "material", "diameter", "tensile_strength", "shear_strength", "damping_ratio"});
      const Node pn = b["particles"];
      if (!pn.raw().is_array() || pn.raw().size() != 2) pn.fail("must be an array of 2 particle indices");
      const long np = static_cast<long>(scene.particles.size());
      long ij[2];
      for (int a = 0; a < 2; ++a) {
        ij[a] = pn.at(a).integer(0);
        if (ij[a] >= np) pn.at(a).fail("particle index " + std::to_string(ij[a]) + " out of range (the scene has " +
                                       std::to_string(np) + " particles, indices 0.." + std::to_string(np - 1) + ")");
      }
      if (ij[0] == ij[1]) pn.fail("a bond needs two different particles");
      add_bond(static_cast<std::uint32_t>(ij[0]), static_cast<std::uint32_t>(ij[1]), bond_spec(b, false));
    }
  }

  // No pair may be bonded twice (explicit and generated bonds together).
  void check_bonds(const Node& root) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> seen;
    for (std::size_t k = 0; k < scene.bonds.size(); ++k) {
      const auto key = std::make_pair(scene.bonds[k].i, scene.bonds[k].j);
      auto [it, fresh] = seen.emplace(key, k);
      if (!fresh)
        root["bonds"].fail("particles " + std::to_string(key.first) + " and " + std::to_string(key.second) +
                           " are bonded twice (bonds " + std::to_string(it->second) + " and " + std::to_string(k) +
                           "; bonds of generators are numbered before the 'bonds' list)");
    }
  }

  // A straight row of `count` touching (or spaced) spheres from `start` along `direction`.
  void beam(const Node& g) {
    g.object({"type", "count", "start", "direction", "spacing", "radius", "material", "velocity", "bond"});
    const long count = g["count"].integer(2);
    if (count > 50000000) g["count"].fail("must be <= 5e7");
    const Vec3 start = g["start"].vec3();
    Vec3 dir = g.vec3_or("direction", {1, 0, 0});
    if (!(norm(dir) > 0)) g["direction"].fail("must be a non-zero vector");
    dir = dir * (1.0 / norm(dir));
    Particle proto;
    proto.radius = g["radius"].positive();
    proto.material = material_ref(g["material"], false);
    proto.velocity = g.vec3_or("velocity", {});
    const double s = g.has("spacing") ? g["spacing"].positive() : 2 * proto.radius;
    for (long k = 0; k < count; ++k) {
      Particle p = proto;
      p.position = start + (static_cast<double>(k) * s) * dir;
      add_particle(p, g.path() + " (generated particle " + std::to_string(k) + ")");
    }
  }

  // Particles from a CSV file: columns id, x, y, z, vx, vy, vz, omegax, omegay, omegaz, radius ('#' comment lines
  // and a header line starting with "id" are skipped). A relative path is relative to the scene file's folder.
  void from_file(const Node& g) {
    g.object({"type", "path", "material"});
    std::filesystem::path path = g["path"].string();
    if (path.is_relative()) {
      const std::filesystem::path base = std::filesystem::path(origin).parent_path();
      if (std::filesystem::exists(std::filesystem::path(origin))) path = base / path;
    }
    const int material = material_ref(g["material"], false);
    std::ifstream in(path);
    if (!in) g["path"].fail("cannot open '" + path.string() + "'");
    std::string line;
    std::size_t line_no = 0, made = 0;
    while (std::getline(in, line)) {
      ++line_no;
      if (line.empty() || line[0] == '#' || line.rfind("id", 0) == 0) continue;
      double v[11];
      std::size_t k = 0, pos = 0;
      while (k < 11 && pos <= line.size()) {
        const std::size_t end = std::min(line.find(',', pos), line.size());
        try {
          std::size_t used = 0;
          v[k] = std::stod(line.substr(pos, end - pos), &used);
        } catch (...) {
          break;
        }
        ++k;
        pos = end + 1;
      }
      if (k != 11)
        g["path"].fail(path.string() + " line " + std::to_string(line_no) +
                       ": expected 11 comma-separated numbers (id, x, y, z, vx, vy, vz, omegax, omegay, omegaz, radius)");
      for (double q : v)
        if (!std::isfinite(q)) g["path"].fail(path.string() + " line " + std::to_string(line_no) + ": non-finite number");
      if (!(v[10] > 0)) g["path"].fail(path.string() + " line " + std::to_string(line_no) + ": radius must be > 0");
      Particle p;
      p.position = {v[1], v[2], v[3]};
      p.velocity = {v[4], v[5], v[6]};
      p.angular_velocity = {v[7], v[8], v[9]};
      p.radius = v[10];
      p.material = material;
      add_particle(p, g.path() + " (" + path.filename().string() + " line " + std::to_string(line_no) + ")");
      ++made;
    }
    if (made == 0) g["path"].fail("'" + path.string() + "' holds no particles");
  }

  // Lattice: `counts` unit cells per axis, `spacing` the nearest-neighbour centre distance.
  // sc 1 particle per cell (a = s); bcc 2 (a = 2 s / sqrt 3); fcc 4 (a = s sqrt 2);
  // hcp 4 per orthorhombic cell (a = s, b = s sqrt 3, c = s sqrt(8/3)).
  // Agglomerate: the lattice points of a sphere (`centre`, `agglomerate_radius`) whose particles lie inside it.
  void lattice(const Node& g, bool agglomerate = false) {
    if (agglomerate)
      g.object({"type", "packing", "centre", "agglomerate_radius", "spacing", "radius", "material", "velocity",
                "angular_velocity", "random_velocity", "bond"});
    else
      g.object({"type", "packing", "counts", "spacing", "origin", "radius", "material", "velocity",
                "angular_velocity", "random_velocity", "bond"});
    const std::string packing = g["packing"].one_of({"sc", "bcc", "fcc", "hcp"});
    const double s = g["spacing"].positive();
    long counts[3];
    Vec3 origin = g.vec3_or("origin", {});
    Vec3 centre;
    double clip = 0;
    const Node cn = agglomerate ? g["agglomerate_radius"] : g["counts"];
    if (agglomerate) {
      centre = g["centre"].vec3();
      const double ra = cn.positive();
      clip = ra - g["radius"].positive();
      if (!(clip >= 0)) cn.fail("must be at least the particle radius");
      // A cube of cells around the sphere (the widest cell edge is s sqrt(8/3) for hcp): clipped below.
      const long m = static_cast<long>(std::ceil(2 * ra / (s * 0.99))) + 2;
      if (m > 2000) cn.fail("spans too many lattice cells (" + std::to_string(m) + " per axis)");
      for (long& c : counts) c = m;
    } else {
      if (!cn.raw().is_array() || cn.raw().size() != 3) cn.fail("must be an array of 3 integers");
      for (int a = 0; a < 3; ++a) counts[a] = cn.at(a).integer(1);
    }
    Particle proto;
    proto.radius = g["radius"].positive();
    proto.material = material_ref(g["material"], false);
    proto.velocity = g.vec3_or("velocity", {});
    proto.angular_velocity = g.vec3_or("angular_velocity", {});
    double amplitude = 0;
    std::uint64_t seed = 0;
    bool sin_hash = false;
    if (g.has("random_velocity")) {
      const Node rv = g["random_velocity"];
      rv.object({"amplitude", "seed", "kind"});
      amplitude = rv["amplitude"].non_negative();
      seed = static_cast<std::uint64_t>(rv.has("seed") ? rv["seed"].integer(0) : 0);
      if (rv.has("kind")) sin_hash = rv["kind"].one_of({"uniform", "sin_hash"}) == "sin_hash";
      if (sin_hash && rv.has("seed")) rv["seed"].fail("the sin_hash kind takes no seed");
    }
    std::vector<Vec3> basis;
    Vec3 cell;
    if (packing == "sc") { cell = {s, s, s}; basis = {{0, 0, 0}}; }
    else if (packing == "bcc") { const double a = 2 * s / std::sqrt(3.0); cell = {a, a, a}; basis = {{0, 0, 0}, {.5, .5, .5}}; }
    else if (packing == "fcc") {
      const double a = s * std::sqrt(2.0);
      cell = {a, a, a};
      basis = {{0, 0, 0}, {.5, .5, 0}, {.5, 0, .5}, {0, .5, .5}};
    } else {
      cell = {s, s * std::sqrt(3.0), s * std::sqrt(8.0 / 3.0)};
      basis = {{0, 0, 0}, {.5, .5, 0}, {.5, 1.0 / 6, .5}, {0, 2.0 / 3, .5}};
    }
    if (agglomerate)  // a lattice point at the centre
      for (int a = 0; a < 3; ++a) origin[a] = centre[a] - static_cast<double>(counts[a] / 2) * cell[a];
    const double total = static_cast<double>(counts[0]) * counts[1] * counts[2] * basis.size();
    if (total > 5e7) cn.fail("would generate " + fmt(total) + " particles (limit 5e7)");
    std::mt19937_64 rng(seed);
    auto uniform = [&rng] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };  // [0, 1), portable
    std::size_t made = 0;
    for (long kz = 0; kz < counts[2]; ++kz)
      for (long ky = 0; ky < counts[1]; ++ky)
        for (long kx = 0; kx < counts[0]; ++kx)
          for (const Vec3& b : basis) {
            Particle p = proto;
            p.position = origin + Vec3{(kx + b.x) * cell.x, (ky + b.y) * cell.y, (kz + b.z) * cell.z};
            if (agglomerate && norm(p.position - centre) > clip * (1 + 1e-12)) continue;
            if (amplitude > 0)
              for (int c = 0; c < 3; ++c) {
                // sin_hash: the peer benchmark's deterministic field (physics-references.md), h in [0, 1).
                double h = 0;
                if (sin_hash) {
                  const double q = 43758.5453 * std::sin(12.9898 * static_cast<double>(made) + 78.233 * (c + 1));
                  h = q - std::floor(q);
                } else {
                  h = uniform();
                }
                p.velocity[c] += amplitude * (2 * h - 1);
              }
            add_particle(p, g.path() + " (generated particle " + std::to_string(made++) + ")");
          }
  }

  void walls(const Node& root) {
    if (!root.has("walls")) return;
    const Node list = root["walls"];
    const std::size_t n = list.array();
    for (std::size_t k = 0; k < n; ++k) {
      const Node w = list.at(k);
      w.object({"type", "point", "normal", "material"});
      w["type"].one_of({"plane"});
      PlaneWall pw;
      pw.point = w["point"].vec3();
      const Vec3 nrm = w["normal"].vec3();
      const double l = norm(nrm);
      if (!(l > 0)) w["normal"].fail("must be a non-zero vector");
      pw.normal = nrm * (1.0 / l);
      pw.material = w.has("material") ? material_ref(w["material"], true) : kRigidMaterial;
      scene.walls.push_back(pw);
    }
  }

  void neighbor(const Node& root) {
    if (!root.has("neighbor")) return;
    const Node nb = root["neighbor"];
    nb.object({"skin", "reorder_every"});
    if (nb.has("skin")) scene.simulator.neighbor_skin = nb["skin"].positive();
    if (nb.has("reorder_every")) scene.simulator.reorder_every = nb["reorder_every"].integer(0);
  }

  void simulator(const Node& root, const std::string& integrator_override) {
    const Node s = root["simulator"];
    s.object({"simulation_step", "saving_step", "end_time", "external_acceleration", "simulation_domain",
              "save_collisions", "collisions_window", "integrator", "instability", "lock_rotation",
              "energy_balance"});
    SimulatorSettings& st = scene.simulator;
    st.lock_rotation = s.has("lock_rotation") && s["lock_rotation"].boolean();
    st.energy_balance = !s.has("energy_balance") || s["energy_balance"].boolean();
    const Node step = s["simulation_step"];
    if (step.raw().is_object()) {
      step.object({"fraction_of_recommended"});
      st.step_fraction_of_recommended = step["fraction_of_recommended"].positive();
    } else if (step.raw().is_number()) {
      st.simulation_step = step.positive();
    } else {
      step.fail("must be a number (seconds) or {\"fraction_of_recommended\": f}");
    }
    st.saving_step = s["saving_step"].positive();
    st.end_time = s["end_time"].positive();
    st.external_acceleration = s.vec3_or("external_acceleration", {});
    if (s.has("simulation_domain")) {
      const Node d = s["simulation_domain"];
      d.object({"min", "max", "periodic"});
      Domain dom{d["min"].vec3(), d["max"].vec3()};
      for (int a = 0; a < 3; ++a)
        if (!(dom.min[a] < dom.max[a])) d["max"].fail("must exceed simulation_domain.min on every axis");
      if (d.has("periodic")) {
        const Node pn = d["periodic"];
        if (!pn.raw().is_array() || pn.raw().size() != 3) pn.fail("must be an array of 3 booleans");
        for (int a = 0; a < 3; ++a) dom.periodic[a] = pn.at(a).boolean();
      }
      st.domain = dom;
    }
    st.save_collisions = s.has("save_collisions") && s["save_collisions"].boolean();
    if (s.has("collisions_window")) {
      const Node w = s["collisions_window"];
      if (!st.save_collisions) w.fail("needs \"save_collisions\": true");
      if (!w.raw().is_array() || w.raw().size() != 2) w.fail("must be an array [t0, t1] of two times in seconds");
      st.collisions_from = w.at(0).number();
      st.collisions_to = w.at(1).number();
      if (!(st.collisions_from >= 0)) w.at(0).fail("must be >= 0");
      if (!(st.collisions_to > st.collisions_from)) w.at(1).fail("must exceed collisions_window[0]");
    }
    if (s.has("integrator")) integrator(s["integrator"]);
    if (!integrator_override.empty()) {
      const auto names = all_method_names();
      if (std::find(names.begin(), names.end(), integrator_override) == names.end())
        throw SceneError("--integrator: '" + integrator_override + "' is not a method (did you mean '" +
                         nearest(integrator_override, names) + "'? 'arkdem methods' lists them)");
      st.integrator.name = integrator_override;
      if (!is_arkode_method(integrator_override)) {
        st.integrator.adaptive = false;
      } else if (st.integrator.adaptive && !load_butcher_table(integrator_override).embedded_order) {
        throw SceneError("--integrator: '" + integrator_override +
                         "' has no embedded method, so it cannot run in the scene's adaptive mode");
      }
    }
    if (s.has("instability")) {
      const Node in = s["instability"];
      in.object({"max_overlap_fraction", "energy_growth"});
      if (in.has("max_overlap_fraction")) {
        const double f = in["max_overlap_fraction"].positive();
        if (f > 1) in["max_overlap_fraction"].fail("must be in (0, 1], got " + fmt(f));
        st.instability.max_overlap_fraction = f;
      }
      if (in.has("energy_growth")) {
        if (!st.energy_balance) in["energy_growth"].fail("needs the energy balance (\"energy_balance\": true in simulator)");
        st.instability.energy_growth = in["energy_growth"].positive();
      }
    }
  }

  // "integrator": "NAME" or {"name": NAME, "adaptive": {"rtol": r, "atol": a}, "min_step": s, "max_step": s,
  //                          "nvector": "arkdem" | "serial"}
  void integrator(const Node& n) {
    IntegratorSettings& is = scene.simulator.integrator;
    const auto names = all_method_names();
    if (n.raw().is_string()) {
      is.name = n.one_of(names);
      return;
    }
    n.object({"name", "adaptive", "min_step", "max_step", "nvector"});
    is.name = n["name"].one_of(names);
    const bool arkode = is_arkode_method(is.name);
    if (n.has("nvector")) {
      if (!arkode) n["nvector"].fail("applies to arkode:* methods only");
      is.nvector = n["nvector"].one_of({"arkdem", "serial"});
    }
    if (n.has("adaptive")) {
      const Node a = n["adaptive"];
      a.object({"rtol", "atol"});
      if (!arkode || !load_butcher_table(is.name).embedded_order)
        a.fail("adaptive stepping needs an ARKODE table with an embedded method ('" + is.name + "' has none)");
      is.adaptive = true;
      if (a.has("rtol")) is.rtol = a["rtol"].positive();
      if (a.has("atol")) is.atol = a["atol"].positive();
    }
    for (const char* key : {"min_step", "max_step"}) {
      if (!n.has(key)) continue;
      if (!is.adaptive) n[key].fail("applies to adaptive mode only (give \"adaptive\")");
      (std::string(key) == "min_step" ? is.min_step : is.max_step) = n[key].positive();
    }
    if (is.min_step && is.max_step && *is.min_step > *is.max_step) n["min_step"].fail("must not exceed max_step");
  }

  // Every material pair that can meet needs an interaction: particle materials among themselves and with walls.
  void check_pairs(const Node& root) {
    std::map<int, std::size_t> used, second;  // material -> first (and second) particle using it
    for (std::size_t i = 0; i < scene.particles.size(); ++i)
      if (!used.emplace(scene.particles[i].material, i).second) second.emplace(scene.particles[i].material, i);
    auto has = [&](int a, int b) {
      for (const auto& in : scene.interactions)
        if ((in.material_a == a && in.material_b == b) || (in.material_a == b && in.material_b == a)) return true;
      return false;
    };
    const Node list = root["interactions"];
    for (auto [a, ia] : used)
      for (auto [b, ib] : used)
        if (a <= b && (a != b || second.count(a)) && !has(a, b))
          list.fail("no interaction for materials ('" + scene.material_name(a) + "', '" + scene.material_name(b) +
                    "'), which can meet (" + particle_path[ia] + " and " +
                    particle_path[a == b ? second[a] : ib] + ")");
    for (std::size_t w = 0; w < scene.walls.size(); ++w)
      for (auto [a, ia] : used)
        if (!has(a, scene.walls[w].material))
          list.fail("no interaction for materials ('" + scene.material_name(a) + "', '" +
                    scene.material_name(scene.walls[w].material) + "'), which can meet (" + particle_path[ia] +
                    " and walls[" + std::to_string(w) + "])");
  }

  void finish(const Node& root) {
    if (scene.particles.empty()) root.fail("the scene has no particles (give 'particles' or 'generators')");
    SimulatorSettings& st = scene.simulator;
    if (st.domain)
      for (std::size_t i = 0; i < scene.particles.size(); ++i)
        if (!st.domain->contains(scene.particles[i].position))
          throw SceneError(origin + ": " + particle_path[i] +
                           ": position lies outside simulator.simulation_domain at t = 0");
    check_pairs(root);
    if (st.domain) {
      // Minimum image needs a periodic length above twice the largest interaction distance (2 R_max + skin).
      double rmin = 1e300, rmax = 0;
      for (const auto& p : scene.particles) { rmin = std::min(rmin, p.radius); rmax = std::max(rmax, p.radius); }
      const double skin = st.neighbor_skin ? *st.neighbor_skin : 0.5 * rmin;
      for (int a = 0; a < 3; ++a)
        if (st.domain->periodic[a] && !(st.domain->max[a] - st.domain->min[a] > 2 * (2 * rmax + skin)))
          root["simulator"]["simulation_domain"]["periodic"].fail(
              "periodic axis " + std::string(1, "xyz"[a]) + " is " + fmt(st.domain->max[a] - st.domain->min[a]) +
              " m long; it must exceed twice the largest interaction distance 2 (2 R_max + skin) = " +
              fmt(2 * (2 * rmax + skin)) + " m");
    }
    if (st.step_fraction_of_recommended)
      st.simulation_step = *st.step_fraction_of_recommended * recommend_timestep(scene).recommended;
    if (st.saving_step < st.simulation_step * (1 - 1e-12))
      root["simulator"]["saving_step"].fail("must be >= the simulation step (" + fmt(st.simulation_step) + " s), got " +
                                            fmt(st.saving_step));
  }
};

std::string line_column(const std::string& text, std::size_t byte) {
  std::size_t line = 1, col = 1;
  for (std::size_t k = 0; k < byte && k < text.size(); ++k) {
    if (text[k] == '\n') { ++line; col = 1; } else ++col;
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(col);
}

}  // namespace

Scene parse_scene(const std::string& json_text, const std::string& origin, const std::string& integrator_override) {
  json j;
  try {
    j = json::parse(json_text);
  } catch (const json::parse_error& e) {
    std::string what = e.what();
    if (auto p = what.find("parse error"); p != std::string::npos) what = what.substr(p);
    throw SceneError(origin + ": " + line_column(json_text, e.byte == 0 ? 0 : e.byte - 1) + ": malformed JSON (" +
                     what + ")");
  } catch (const json::out_of_range& e) {  // a number beyond the range of a double, e.g. 1e999
    std::string what = e.what();
    if (auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    throw SceneError(origin + ": malformed JSON (" + what + "): numbers must be finite doubles");
  }
  Parser p{origin, {}, {}, {}};
  const Node root(j, "", origin);
  root.object({"materials", "interactions", "particles", "generators", "bonds", "walls", "neighbor", "simulator"});
  p.materials(root);
  p.interactions(root);
  p.particles(root);
  p.generators(root);
  p.bonds(root);
  p.check_bonds(root);
  p.walls(root);
  p.neighbor(root);
  p.simulator(root, integrator_override);
  p.finish(root);
  if (!integrator_override.empty()) {
    if (j["simulator"].contains("integrator") && j["simulator"]["integrator"].is_object())
      j["simulator"]["integrator"]["name"] = integrator_override;
    else
      j["simulator"]["integrator"] = integrator_override;
  }
  p.scene.source_json = j.dump(2);
  return std::move(p.scene);
}

Scene load_scene_file(const std::string& path, const std::string& integrator_override) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SceneError(path + ": cannot open the scene file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_scene(ss.str(), path, integrator_override);
}

}  // namespace arkdem
