#include "arkdem/io/result_writer.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <vector>

#include "arkdem/io/xdmf.hpp"
#include "arkdem/version.hpp"

namespace arkdem {

namespace {

void check(herr_t status, const char* what) {
  if (status < 0) throw std::runtime_error(std::string("HDF5 error: ") + what);
}
hid_t check_id(hid_t id, const char* what) {
  if (id < 0) throw std::runtime_error(std::string("HDF5 error: ") + what);
  return id;
}

hid_t string_type() {
  const hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return t;
}

void write_string_attr(hid_t obj, const char* name, const std::string& value) {
  const hid_t t = string_type();
  const hid_t sp = H5Screate(H5S_SCALAR);
  const hid_t a = check_id(H5Acreate2(obj, name, t, sp, H5P_DEFAULT, H5P_DEFAULT), name);
  const char* p = value.c_str();
  check(H5Awrite(a, t, &p), name);
  H5Aclose(a); H5Sclose(sp); H5Tclose(t);
}

template <class T>
void write_scalar_attr(hid_t obj, const char* name, hid_t type, T value) {
  const hid_t sp = H5Screate(H5S_SCALAR);
  const hid_t a = check_id(H5Acreate2(obj, name, type, sp, H5P_DEFAULT, H5P_DEFAULT), name);
  check(H5Awrite(a, type, &value), name);
  H5Aclose(a); H5Sclose(sp);
}

void write_string_dataset(hid_t loc, const char* name, const std::string& value) {
  const hid_t t = string_type();
  const hid_t sp = H5Screate(H5S_SCALAR);
  const hid_t d = check_id(H5Dcreate2(loc, name, t, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), name);
  const char* p = value.c_str();
  check(H5Dwrite(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, &p), name);
  H5Dclose(d); H5Sclose(sp); H5Tclose(t);
}

template <class T>
void write_scalar_dataset(hid_t loc, const char* name, hid_t type, T value) {
  const hid_t sp = H5Screate(H5S_SCALAR);
  const hid_t d = check_id(H5Dcreate2(loc, name, type, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), name);
  check(H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, &value), name);
  H5Dclose(d); H5Sclose(sp);
}

void write_vector_dataset(hid_t loc, const char* name, const std::vector<double>& v) {
  const hsize_t n = v.size();
  const hid_t sp = H5Screate_simple(1, &n, nullptr);
  const hid_t d = check_id(H5Dcreate2(loc, name, H5T_IEEE_F64LE, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), name);
  if (n) check(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), name);
  H5Dclose(d); H5Sclose(sp);
}

// A dataset growing along its first axis (time, or collision rows), chunked `rows` entries at a time.
struct Series {
  hid_t id = -1;
  int rank = 1;
  hsize_t dims[3] = {0, 0, 0};
  hid_t mem_type = H5T_NATIVE_DOUBLE;

  void create(hid_t loc, const char* name, hid_t file_type, hid_t mtype, std::initializer_list<hsize_t> tail,
              hsize_t rows = 1) {
    rank = 1 + static_cast<int>(tail.size());
    mem_type = mtype;
    hsize_t maxd[3] = {H5S_UNLIMITED, 0, 0}, chunk[3] = {rows, 0, 0};
    int k = 1;
    for (hsize_t t : tail) {
      dims[k] = t; maxd[k] = t;
      chunk[k] = (k == 1) ? std::max<hsize_t>(1, std::min<hsize_t>(t, kChunkParticles)) : t;
      ++k;
    }
    if (rank == 1) chunk[0] = std::max<hsize_t>(rows, 1024);
    dims[0] = 0;
    const hid_t sp = H5Screate_simple(rank, dims, maxd);
    const hid_t pl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(pl, rank, chunk);
    const hid_t ap = access(rank, chunk[0]);
    id = check_id(H5Dcreate2(loc, name, file_type, sp, H5P_DEFAULT, pl, ap), name);
    H5Pclose(ap); H5Pclose(pl); H5Sclose(sp);
  }
  // A series of one time point per chunk row ([time, n] or [time, n, 3]) is written whole chunks at a time: no chunk
  // cache (it would hold a chunk of every such series, 0.8 MB each, for nothing). The others keep HDF5's default.
  static hid_t access(int rank, hsize_t chunk_rows) {
    const hid_t ap = H5Pcreate(H5P_DATASET_ACCESS);
    if (rank >= 2 && chunk_rows == 1) H5Pset_chunk_cache(ap, 0, 0, 1.0);
    return ap;
  }
  static constexpr hsize_t kChunkParticles = 32768;  // chunk length along the particle axis
  // An existing series of a file being continued.
  void open(hid_t loc, const char* name, hid_t mtype) {
    mem_type = mtype;
    hsize_t chunk_rows = 0;
    {
      const hid_t d = check_id(H5Dopen2(loc, name, H5P_DEFAULT), name);
      const hid_t cp = H5Dget_create_plist(d);
      hsize_t chunk[3] = {0, 0, 0};
      rank = H5Pget_chunk(cp, 3, chunk);
      chunk_rows = chunk[0];
      H5Pclose(cp);
      H5Dclose(d);
    }
    const hid_t ap = access(rank, chunk_rows);
    id = check_id(H5Dopen2(loc, name, ap), name);
    H5Pclose(ap);
    const hid_t sp = H5Dget_space(id);
    rank = H5Sget_simple_extent_ndims(sp);
    H5Sget_simple_extent_dims(sp, dims, nullptr);
    H5Sclose(sp);
  }
  void write_rows(hsize_t row, hsize_t count, const void* data) {
    if (count == 0) return;
    hsize_t start[3] = {row, 0, 0}, cnt[3] = {count, dims[1], dims[2]};
    const hid_t fs = H5Dget_space(id);
    H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, nullptr, cnt, nullptr);
    const hid_t ms = H5Screate_simple(rank, cnt, nullptr);
    const herr_t st = H5Dwrite(id, mem_type, ms, fs, H5P_DEFAULT, data);
    H5Sclose(ms); H5Sclose(fs);
    check(st, "write");
  }
  void append_rows(hsize_t count, const void* data) {
    if (count == 0) return;
    const hsize_t row = dims[0];
    dims[0] += count;
    check(H5Dset_extent(id, dims), "extend");
    write_rows(row, count, data);
  }
  void append(const void* data) { append_rows(1, data); }
  // One time point of a per-particle series ([time, n] or [time, n, 3]) from an array in the system's memory order,
  // written in the user's order: gathered through `buf` a slab of particles at a time (no full-size copy).
  template <class T>
  void append_user_order(const T* data, const std::vector<std::uint32_t>& pos, std::vector<T>& buf) {
    if (pos.empty()) { append(data); return; }
    const hsize_t row = dims[0];
    dims[0] += 1;
    check(H5Dset_extent(id, dims), "extend");
    const hsize_t n = dims[1];
    constexpr hsize_t kSlab = kChunkParticles;  // whole chunks
    buf.resize(std::min(n, kSlab));
    for (hsize_t u0 = 0; u0 < n; u0 += kSlab) {
      const hsize_t count = std::min(kSlab, n - u0);
      for (hsize_t u = 0; u < count; ++u) buf[u] = data[pos[u0 + u]];
      hsize_t start[3] = {row, u0, 0}, cnt[3] = {1, count, dims[2]};
      const hid_t fs = H5Dget_space(id);
      H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, nullptr, cnt, nullptr);
      const hid_t ms = H5Screate_simple(rank, cnt, nullptr);
      const herr_t st = H5Dwrite(id, mem_type, ms, fs, H5P_DEFAULT, buf.data());
      H5Sclose(ms); H5Sclose(fs);
      check(st, "write");
    }
  }
  void close() { if (id >= 0) H5Dclose(id); id = -1; }
};

// Whole arrays of the checkpoint: [n] or [n, k] datasets, read back with their shape checked.
void write_array(hid_t loc, const char* name, hid_t file_type, hid_t mem_type, const void* data, hsize_t n,
                 hsize_t k = 0) {
  const hsize_t dims[2] = {n, k};
  const hid_t sp = H5Screate_simple(k ? 2 : 1, dims, nullptr);
  const hid_t d = check_id(H5Dcreate2(loc, name, file_type, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), name);
  if (n) check(H5Dwrite(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), name);
  H5Dclose(d); H5Sclose(sp);
}
template <class T>
void write_vec(hid_t loc, const char* name, hid_t file_type, hid_t mem_type, const std::vector<T>& v, hsize_t k = 0) {
  const std::size_t per = k ? k : 1;
  write_array(loc, name, file_type, mem_type, v.data(), v.size() * (sizeof(T) / H5Tget_size(mem_type)) / per, k);
}
template <class T>
std::vector<T> read_vec(hid_t loc, const char* name, hid_t mem_type, const std::string& file) {
  const hid_t d = H5Dopen2(loc, name, H5P_DEFAULT);
  if (d < 0) throw std::runtime_error(file + ": /checkpoint/" + name + " is missing");
  const hid_t sp = H5Dget_space(d);
  const hssize_t count = H5Sget_simple_extent_npoints(sp);
  H5Sclose(sp);
  const std::size_t per = sizeof(T) / H5Tget_size(mem_type);
  if (count % static_cast<hssize_t>(per) != 0) {
    H5Dclose(d);
    throw std::runtime_error(file + ": /checkpoint/" + name + " has the wrong shape");
  }
  std::vector<T> v(static_cast<std::size_t>(count) / per);
  const herr_t st = count ? H5Dread(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) : 0;
  H5Dclose(d);
  if (st < 0) throw std::runtime_error(file + ": cannot read /checkpoint/" + name);
  return v;
}
template <class T>
T read_scalar_attr(hid_t obj, const char* name, hid_t type, const std::string& file) {
  T value{};
  const hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
  if (a < 0) throw std::runtime_error(file + ": attribute '" + name + "' is missing");
  const herr_t st = H5Aread(a, type, &value);
  H5Aclose(a);
  if (st < 0) throw std::runtime_error(file + ": cannot read attribute '" + name + "'");
  return value;
}
// One variable-length string from an open attribute or scalar dataset; false if it cannot be read.
bool read_vlen_string(hid_t id, bool attribute, std::string& out) {
  const hid_t t = string_type();
  char* p = nullptr;
  const herr_t st = attribute ? H5Aread(id, t, &p) : H5Dread(id, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, &p);
  out = p ? p : "";
  if (p) H5free_memory(p);
  H5Tclose(t);
  return st >= 0;
}
std::string read_string_attr(hid_t obj, const char* name, const std::string& file) {
  const hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
  if (a < 0) throw std::runtime_error(file + ": attribute '" + name + "' is missing");
  std::string v;
  const bool ok = read_vlen_string(a, true, v);
  H5Aclose(a);
  if (!ok) throw std::runtime_error(file + ": cannot read attribute '" + name + "'");
  return v;
}
std::string read_string_dataset(hid_t loc, const char* name, const std::string& file) {
  const hid_t d = H5Dopen2(loc, name, H5P_DEFAULT);
  if (d < 0) throw std::runtime_error(file + ": /run/" + name + " is missing");
  std::string v;
  const bool ok = read_vlen_string(d, false, v);
  H5Dclose(d);
  if (!ok) throw std::runtime_error(file + ": cannot read /run/" + name);
  return v;
}
bool exists(hid_t loc, const char* name) { return H5Lexists(loc, name, H5P_DEFAULT) > 0; }

// A per-particle property in the user's order: `pos` = DemSystem::memory_positions(), empty when the memory order
// is the user's.
template <class T>
std::vector<T> user_order(const std::vector<std::uint32_t>& pos, const std::vector<T>& a) {
  if (pos.empty()) return a;
  std::vector<T> out(a.size());
  for (std::size_t u = 0; u < a.size(); ++u) out[u] = a[pos[u]];
  return out;
}

// The open collisions of a checkpoint: one row of doubles per record.
constexpr hsize_t kCollisionDoubles = 10;
void pack_record(const CollisionRecord& r, double* d) {
  const double v[kCollisionDoubles] = {r.time_start, r.time_end, r.max_total_force, r.max_normal_force,
                                       r.max_tangential_force, r.normal_velocity, r.tangential_velocity,
                                       r.contact_point.x, r.contact_point.y, r.contact_point.z};
  std::copy(v, v + kCollisionDoubles, d);
}
CollisionRecord unpack_record(std::int64_t a, std::int64_t b, const double* d) {
  CollisionRecord r;
  r.particle_a = a; r.particle_b = b;
  r.time_start = d[0]; r.time_end = d[1]; r.max_total_force = d[2]; r.max_normal_force = d[3];
  r.max_tangential_force = d[4]; r.normal_velocity = d[5]; r.tangential_velocity = d[6];
  r.contact_point = {d[7], d[8], d[9]};
  return r;
}

}  // namespace

struct ResultWriter::Impl {
  hid_t file = -1;
  Series time, position, velocity, angular_velocity, active;
  Series e_kin, e_rot, e_el, e_diss, e_ext, e_removed, e_bond, e_break;
  Series bond_active, bond_broken, bond_force, bond_moment;
  Series c_a, c_b, c_t0, c_t1, c_ftot, c_fn, c_ft, c_vn, c_vt, c_point;
  bool collisions = false;
  std::vector<double> times;  // saved times (for the sidecar)
  std::size_t particles = 0;
  std::vector<Vec3> zeros;
  std::vector<Vec3> slab3;  // gathering buffers of append_user_order
  std::vector<std::uint8_t> slab1;
  std::vector<std::uint8_t> flags;
  std::vector<Series*> all() {
    return {&time, &position, &velocity, &angular_velocity, &active, &e_kin, &e_rot, &e_el, &e_diss, &e_ext,
            &e_removed, &e_bond, &e_break, &bond_active, &bond_broken, &bond_force, &bond_moment,
            &c_a, &c_b, &c_t0, &c_t1, &c_ftot, &c_fn, &c_ft, &c_vn, &c_vt, &c_point};
  }
  void close() {
    for (Series* s : all()) s->close();
    if (file >= 0) H5Fclose(file);
    file = -1;
  }
};

namespace {
// The per-time-point series, one list for creating a file and for opening one to continue: member, path, file and
// memory type, shape after the time axis (N particles or B bonds, times 3 for vectors).
enum class Tail { None, N, N3, B, B3 };
struct SeriesSpec {
  Series ResultWriter::Impl::*member;
  const char* path;
  hid_t file_type, mem_type;
  Tail tail;
};
const SeriesSpec* series_specs(std::size_t& count) {
  using I = ResultWriter::Impl;
  static const SeriesSpec specs[] = {
      {&I::time, "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, Tail::None},
      {&I::position, "particles/position", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, Tail::N3},
      {&I::velocity, "particles/velocity", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, Tail::N3},
      {&I::angular_velocity, "particles/angular_velocity", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, Tail::N3},
      {&I::active, "particles/active", H5T_STD_U8LE, H5T_NATIVE_UINT8, Tail::N},
      {&I::e_kin, "energy/kinetic_translational", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, Tail::None},
      {&I::e_rot, "energy/kinetic_rotational", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, Tail::None},
      {&I::e_el, "energy/elastic", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, Tail::None},
      {&I::e_diss, "energy/dissipated", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, Tail::None},
      {&I::e_ext, "energy/external_work", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, Tail::None},
      {&I::e_removed, "energy/removed_by_domain", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, Tail::None},
      {&I::e_bond, "energy/elastic_bond", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, Tail::None},
      {&I::e_break, "energy/released_by_breakage", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, Tail::None},
      {&I::bond_active, "bonds/active", H5T_STD_U8LE, H5T_NATIVE_UINT8, Tail::B},
      {&I::bond_broken, "bonds/broken", H5T_STD_U8LE, H5T_NATIVE_UINT8, Tail::B},
      {&I::bond_force, "bonds/force", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, Tail::B3},
      {&I::bond_moment, "bonds/moment", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, Tail::B3},
  };
  count = sizeof specs / sizeof specs[0];
  return specs;
}
// Creates (or, continuing, opens) every series the system needs: the bond ones only with bonds.
void for_each_series(ResultWriter::Impl& m, const DemSystem& sys, hid_t root, bool create) {
  std::size_t count = 0;
  const SeriesSpec* specs = series_specs(count);
  const hsize_t n = sys.state().size(), nb = sys.scene().bonds.size();
  for (std::size_t k = 0; k < count; ++k) {
    const SeriesSpec& sp = specs[k];
    const bool bond = sp.tail == Tail::B || sp.tail == Tail::B3;
    if (bond && !sys.has_bonds()) continue;
    Series& s = m.*sp.member;
    if (!create) { s.open(root, sp.path, sp.mem_type); continue; }
    switch (sp.tail) {
      case Tail::None: s.create(root, sp.path, sp.file_type, sp.mem_type, {}); break;
      case Tail::N: s.create(root, sp.path, sp.file_type, sp.mem_type, {n}); break;
      case Tail::N3: s.create(root, sp.path, sp.file_type, sp.mem_type, {n, 3}); break;
      case Tail::B: s.create(root, sp.path, sp.file_type, sp.mem_type, {nb}); break;
      case Tail::B3: s.create(root, sp.path, sp.file_type, sp.mem_type, {nb, 3}); break;
    }
  }
}

const char* const kCollisionNames[] = {"particle_a", "particle_b", "time_start", "time_end", "max_total_force",
                                       "max_normal_force", "max_tangential_force", "normal_velocity",
                                       "tangential_velocity", "contact_point"};
constexpr hsize_t kCollisionChunk = 4096;
}  // namespace

ResultWriter::ResultWriter(const std::string& path, const DemSystem& sys, const std::string& integrator, double step,
                           const std::string& scene_origin)
    : impl_(new Impl), path_(path), partial_(path + ".partial") {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are reported through exceptions
  Impl& m = *impl_;
  m.file = H5Fcreate(partial_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (m.file < 0) { delete impl_; impl_ = nullptr; throw std::runtime_error(partial_ + ": cannot create the result file"); }
  try {
    const hid_t root = m.file;
    write_string_attr(root, "format", "arkdem-result");
    write_scalar_attr<long long>(root, "format_version", H5T_NATIVE_LLONG, 1);
    write_string_attr(root, "arkdem_version", kVersion);
    write_string_attr(root, "scene_json", sys.scene().source_json);
    write_string_attr(root, "scene_origin", scene_origin);
    write_string_attr(root, "integrator", integrator);
    write_scalar_attr<double>(root, "simulation_step", H5T_NATIVE_DOUBLE, step);
    write_scalar_attr<double>(root, "saving_step", H5T_NATIVE_DOUBLE, sys.scene().simulator.saving_step);
    write_scalar_attr<double>(root, "end_time", H5T_NATIVE_DOUBLE, sys.scene().simulator.end_time);
    write_scalar_attr<double>(root, "neighbor_skin", H5T_NATIVE_DOUBLE, sys.skin());
    write_scalar_attr<int>(root, "rotation", H5T_NATIVE_INT, sys.rotation() ? 1 : 0);

    const hsize_t n = sys.state().size();
    const hid_t gp = H5Gcreate2(root, "particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const std::vector<std::uint32_t> pos = sys.reordered() ? sys.memory_positions() : std::vector<std::uint32_t>{};
    write_vector_dataset(gp, "radius", user_order(pos, sys.props().radius));
    write_vector_dataset(gp, "mass", user_order(pos, sys.props().mass));
    write_array(gp, "material", H5T_STD_I32LE, H5T_NATIVE_INT, user_order(pos, sys.props().material).data(), n);
    H5Gclose(gp);
    H5Gclose(H5Gcreate2(root, "energy", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    if (sys.has_bonds()) {
      const hsize_t nb = sys.scene().bonds.size();
      const hid_t gb = H5Gcreate2(root, "bonds", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      std::vector<std::uint32_t> pairs;
      for (const Bond& b : sys.scene().bonds) { pairs.push_back(b.i); pairs.push_back(b.j); }
      write_array(gb, "pairs", H5T_STD_U32LE, H5T_NATIVE_UINT32, pairs.data(), nb, 2);
      std::vector<double> diam;
      for (const Bond& b : sys.scene().bonds) diam.push_back(b.diameter);
      write_vector_dataset(gb, "diameter", diam);
      H5Gclose(gb);
    }
    for_each_series(m, sys, root, true);
    if (sys.scene().simulator.save_collisions) {
      m.collisions = true;
      const hid_t gc = H5Gcreate2(root, "collisions", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      write_scalar_attr<double>(gc, "window_start", H5T_NATIVE_DOUBLE, sys.scene().simulator.collisions_from);
      write_scalar_attr<double>(gc, "window_end", H5T_NATIVE_DOUBLE, sys.scene().simulator.collisions_to);
      m.c_a.create(gc, kCollisionNames[0], H5T_STD_I64LE, H5T_NATIVE_INT64, {}, kCollisionChunk);
      m.c_b.create(gc, kCollisionNames[1], H5T_STD_I64LE, H5T_NATIVE_INT64, {}, kCollisionChunk);
      Series* d[] = {&m.c_t0, &m.c_t1, &m.c_ftot, &m.c_fn, &m.c_ft, &m.c_vn, &m.c_vt};
      for (int k = 0; k < 7; ++k) d[k]->create(gc, kCollisionNames[2 + k], H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {}, kCollisionChunk);
      m.c_point.create(gc, kCollisionNames[9], H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {3}, kCollisionChunk);
      H5Gclose(gc);
    }
    m.particles = n;
    if (!sys.rotation()) m.zeros.assign(n, Vec3{});
  } catch (...) {
    m.close();
    std::remove(partial_.c_str());
    delete impl_;
    impl_ = nullptr;
    throw;
  }
}

ResultWriter::ResultWriter(Continue, const std::string& path, const DemSystem& sys, double end_time)
    : impl_(new Impl), path_(path), partial_(path + ".partial") {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  std::error_code ec;
  std::filesystem::copy_file(path_, partial_, std::filesystem::copy_options::overwrite_existing, ec);
  if (ec) { delete impl_; impl_ = nullptr; throw std::runtime_error(partial_ + ": cannot copy the result to continue it: " + ec.message()); }
  Impl& m = *impl_;
  m.file = H5Fopen(partial_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  try {
    if (m.file < 0) throw std::runtime_error(path_ + ": cannot open the result file for writing");
    const hid_t root = m.file;
    for (const char* g : {"run", "checkpoint"})
      if (exists(root, g)) check(H5Ldelete(root, g, H5P_DEFAULT), g);
    {  // the new end time
      const hid_t a = check_id(H5Aopen(root, "end_time", H5P_DEFAULT), "end_time");
      check(H5Awrite(a, H5T_NATIVE_DOUBLE, &end_time), "end_time");
      H5Aclose(a);
    }
    for_each_series(m, sys, root, false);
    if (sys.scene().simulator.save_collisions) {
      m.collisions = true;
      m.c_a.open(root, "collisions/particle_a", H5T_NATIVE_INT64);
      m.c_b.open(root, "collisions/particle_b", H5T_NATIVE_INT64);
      Series* d[] = {&m.c_t0, &m.c_t1, &m.c_ftot, &m.c_fn, &m.c_ft, &m.c_vn, &m.c_vt, &m.c_point};
      for (int k = 0; k < 8; ++k)
        d[k]->open(root, (std::string("collisions/") + kCollisionNames[2 + k]).c_str(), H5T_NATIVE_DOUBLE);
      collision_rows_ = m.c_a.dims[0];
    }
    if (m.position.dims[1] != sys.state().size()) throw std::runtime_error(path_ + ": the particle count differs from the scene's");
    saved_ = m.time.dims[0];
    m.times.resize(saved_);
    if (saved_) check(H5Dread(m.time.id, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, m.times.data()), "time");
    m.particles = sys.state().size();
    if (!sys.rotation()) m.zeros.assign(m.particles, Vec3{});
  } catch (...) {
    m.close();
    std::remove(partial_.c_str());
    delete impl_;
    impl_ = nullptr;
    throw;
  }
}

ResultWriter::~ResultWriter() {
  if (!impl_) return;
  impl_->close();
  if (!finished_) std::remove(partial_.c_str());  // an abandoned run leaves nothing that looks like a result
  delete impl_;
}

void ResultWriter::append(double t, const DemSystem& sys) {
  Impl& m = *impl_;
  const State& s = sys.state();
  const Energies e = sys.energies();
  m.time.append(&t);
  m.times.push_back(t);
  // memory position of each user number (empty: the same order)
  const std::vector<std::uint32_t> pos = sys.reordered() ? sys.memory_positions() : std::vector<std::uint32_t>{};
  m.position.append_user_order(s.x.data(), pos, m.slab3);
  m.velocity.append_user_order(s.v.data(), pos, m.slab3);
  if (s.has_rotation()) m.angular_velocity.append_user_order(s.w.data(), pos, m.slab3);
  else m.angular_velocity.append(m.zeros.data());
  m.active.append_user_order(s.active.data(), pos, m.slab1);
  m.e_kin.append(&e.kinetic_translational);
  m.e_rot.append(&e.kinetic_rotational);
  m.e_el.append(&e.elastic);
  m.e_diss.append(&e.dissipated);
  m.e_ext.append(&e.external_work);
  m.e_removed.append(&e.removed);
  m.e_bond.append(&e.elastic_bond);
  m.e_break.append(&e.released_by_breakage);
  if (sys.has_bonds()) {
    const auto& st = sys.bond_status();
    m.flags.resize(st.size());
    for (std::size_t b = 0; b < st.size(); ++b) m.flags[b] = st[b] == DemSystem::BondStatus::Intact;
    m.bond_active.append(m.flags.data());
    for (std::size_t b = 0; b < st.size(); ++b) m.flags[b] = st[b] == DemSystem::BondStatus::Broken;
    m.bond_broken.append(m.flags.data());
    m.bond_force.append(sys.forces().bond_force.data());
    m.bond_moment.append(sys.forces().bond_moment.data());
  }
  H5Fflush(m.file, H5F_SCOPE_GLOBAL);
  ++saved_;
}

namespace {
// Column-wise copies of records for one write.
struct CollisionColumns {
  std::vector<std::int64_t> a, b;
  std::vector<double> d[7];
  std::vector<Vec3> point;
  explicit CollisionColumns(const std::vector<CollisionRecord>& rs) {
    for (const CollisionRecord& r : rs) {
      a.push_back(r.particle_a); b.push_back(r.particle_b);
      const double v[7] = {r.time_start, r.time_end, r.max_total_force, r.max_normal_force, r.max_tangential_force,
                           r.normal_velocity, r.tangential_velocity};
      for (int k = 0; k < 7; ++k) d[k].push_back(v[k]);
      point.push_back(r.contact_point);
    }
  }
};
}  // namespace

void ResultWriter::append_collisions(const std::vector<CollisionRecord>& records) {
  Impl& m = *impl_;
  if (!m.collisions) throw std::logic_error("append_collisions: the scene does not save collisions");
  if (records.empty()) return;
  const CollisionColumns c(records);
  const hsize_t k = records.size();
  m.c_a.append_rows(k, c.a.data());
  m.c_b.append_rows(k, c.b.data());
  Series* d[] = {&m.c_t0, &m.c_t1, &m.c_ftot, &m.c_fn, &m.c_ft, &m.c_vn, &m.c_vt};
  for (int j = 0; j < 7; ++j) d[j]->append_rows(k, c.d[j].data());
  m.c_point.append_rows(k, c.point.data());
  collision_rows_ += k;
  H5Fflush(m.file, H5F_SCOPE_GLOBAL);
}

void ResultWriter::rewrite_collision(std::int64_t row, const CollisionRecord& r) {
  Impl& m = *impl_;
  if (row < 0 || static_cast<std::uint64_t>(row) >= collision_rows_) throw std::logic_error("rewrite_collision: no such row");
  const CollisionColumns c({r});
  const hsize_t at = static_cast<hsize_t>(row);
  m.c_a.write_rows(at, 1, c.a.data());
  m.c_b.write_rows(at, 1, c.b.data());
  Series* d[] = {&m.c_t0, &m.c_t1, &m.c_ftot, &m.c_fn, &m.c_ft, &m.c_vn, &m.c_vt};
  for (int j = 0; j < 7; ++j) d[j]->write_rows(at, 1, c.d[j].data());
  m.c_point.write_rows(at, 1, c.point.data());
}

namespace {
// The system's arrays and numbers, as DemSystem::write_checkpoint hands them over.
struct CheckpointOut {
  hid_t g;
  void operator()(const char* name, const std::vector<Vec3>& v) { write_vec(g, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v, 3); }
  void operator()(const char* name, const std::vector<Vec3f>& v) { write_vec(g, name, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, v, 3); }
  void operator()(const char* name, const std::vector<BondState>& v) { write_vec(g, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v, 7); }
  void operator()(const char* name, const std::vector<double>& v) { write_vec(g, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v); }
  void operator()(const char* name, const std::vector<std::uint8_t>& v) { write_vec(g, name, H5T_STD_U8LE, H5T_NATIVE_UINT8, v); }
  void operator()(const char* name, const std::vector<std::uint32_t>& v) { write_vec(g, name, H5T_STD_U32LE, H5T_NATIVE_UINT32, v); }
  void operator()(const char* name, double x) { write_scalar_attr<double>(g, name, H5T_NATIVE_DOUBLE, x); }
  void operator()(const char* name, std::uint64_t x) {
    write_scalar_attr<unsigned long long>(g, name, H5T_NATIVE_ULLONG, static_cast<unsigned long long>(x));
  }
};

void write_checkpoint(hid_t file, const RunCheckpoint& cp, const DemSystem& sys) {
  const hid_t g = check_id(H5Gcreate2(file, "checkpoint", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "checkpoint");
  const hid_t F = H5T_IEEE_F64LE, D = H5T_NATIVE_DOUBLE;
  write_scalar_attr<unsigned long long>(g, "steps", H5T_NATIVE_ULLONG, cp.steps);
  write_scalar_attr<double>(g, "time", D, cp.time);
  write_scalar_attr<double>(g, "simulation_step", D, cp.step);
  write_string_attr(g, "integrator", cp.integrator);
  write_scalar_attr<unsigned long long>(g, "collision_rows", H5T_NATIVE_ULLONG, cp.collision_rows);
  CheckpointOut out{g};
  sys.write_checkpoint(out);
  write_vec(g, "integrator_state", F, D, cp.integrator_state);
  std::vector<std::int64_t> rows, a, b;
  std::vector<double> data;
  for (const OpenCollision& o : cp.open_collisions) {
    rows.push_back(o.row); a.push_back(o.record.particle_a); b.push_back(o.record.particle_b);
    data.resize(data.size() + kCollisionDoubles);
    pack_record(o.record, data.data() + data.size() - kCollisionDoubles);
  }
  write_vec(g, "open_collision_row", H5T_STD_I64LE, H5T_NATIVE_INT64, rows);
  write_vec(g, "open_collision_a", H5T_STD_I64LE, H5T_NATIVE_INT64, a);
  write_vec(g, "open_collision_b", H5T_STD_I64LE, H5T_NATIVE_INT64, b);
  write_vec(g, "open_collision_data", F, D, data, kCollisionDoubles);
  H5Gclose(g);
}

std::string xdmf_name(const std::string& path) {
  const std::filesystem::path p(path);
  if (p.extension() == ".h5" || p.extension() == ".hdf5") return std::filesystem::path(p).replace_extension(".xdmf").string();
  return path + ".xdmf";
}
}  // namespace

std::string ResultWriter::xdmf_path() const { return xdmf_name(path_); }

void ResultWriter::finish(const RunSummary& r, const RunCheckpoint* checkpoint, const DemSystem* sys) {
  Impl& m = *impl_;
  const hid_t g = check_id(H5Gcreate2(m.file, "run", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "run");
  write_string_dataset(g, "status", r.status);
  write_string_dataset(g, "message", r.message);
  write_scalar_dataset<long long>(g, "steps", H5T_NATIVE_LLONG, static_cast<long long>(r.steps));
  write_scalar_dataset<double>(g, "wall_time", H5T_NATIVE_DOUBLE, r.wall_time);
  write_scalar_dataset<double>(g, "final_time", H5T_NATIVE_DOUBLE, r.final_time);
  write_scalar_dataset<long long>(g, "neighbor_rebuilds", H5T_NATIVE_LLONG, static_cast<long long>(r.neighbor_rebuilds));
  write_scalar_dataset<long long>(g, "rhs_evaluations", H5T_NATIVE_LLONG, static_cast<long long>(r.rhs_evaluations));
  write_scalar_dataset<long long>(g, "rejected_steps", H5T_NATIVE_LLONG, static_cast<long long>(r.rejected_steps));
  H5Gclose(g);
  if (checkpoint) {
    if (!sys) throw std::logic_error("ResultWriter::finish: a checkpoint needs its system");
    write_checkpoint(m.file, *checkpoint, *sys);
  }
  m.close();
  // The sidecar first (write_xdmf writes aside and renames), then the result: whoever sees the result sees its
  // sidecar complete (a snapshot watched for by a script or the run-control tests, ParaView).
  write_xdmf(xdmf_path(), std::filesystem::path(path_).filename().string(), m.particles, m.times);
  std::error_code ec;
  std::filesystem::rename(partial_, path_, ec);
  if (ec) throw std::runtime_error(path_ + ": cannot move the finished result into place: " + ec.message());
  finished_ = true;
}

StoredRun read_stored_run(const std::string& path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  if (!std::filesystem::exists(path)) throw std::runtime_error(path + ": no such result file");
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error(path + ": not a readable HDF5 file");
  StoredRun s;
  try {
    if (read_string_attr(f, "format", path) != "arkdem-result") throw std::runtime_error(path + ": not an arkdem result file");
    s.scene_json = read_string_attr(f, "scene_json", path);
    s.scene_origin = H5Aexists(f, "scene_origin") > 0 ? read_string_attr(f, "scene_origin", path) : "";
    s.integrator = read_string_attr(f, "integrator", path);
    s.end_time = read_scalar_attr<double>(f, "end_time", H5T_NATIVE_DOUBLE, path);
    if (!exists(f, "run")) throw std::runtime_error(path + ": /run is missing (the run did not end correctly)");
    const hid_t g = H5Gopen2(f, "run", H5P_DEFAULT);
    s.status = read_string_dataset(g, "status", path);
    H5Gclose(g);
    s.has_checkpoint = exists(f, "checkpoint");
    if (s.has_checkpoint) {
      const hid_t c = H5Gopen2(f, "checkpoint", H5P_DEFAULT);
      RunCheckpoint& cp = s.checkpoint;
      SystemCheckpoint& y = cp.system;
      const hid_t D = H5T_NATIVE_DOUBLE;
      cp.steps = read_scalar_attr<unsigned long long>(c, "steps", H5T_NATIVE_ULLONG, path);
      cp.time = read_scalar_attr<double>(c, "time", D, path);
      cp.step = read_scalar_attr<double>(c, "simulation_step", D, path);
      cp.integrator = read_string_attr(c, "integrator", path);
      y.dissipated = read_scalar_attr<double>(c, "dissipated", D, path);
      y.external_work = read_scalar_attr<double>(c, "external_work", D, path);
      y.removed = read_scalar_attr<double>(c, "removed", D, path);
      y.released = read_scalar_attr<double>(c, "released", D, path);
      y.initial_energy = read_scalar_attr<double>(c, "initial_energy", D, path);
      y.elastic = read_scalar_attr<double>(c, "elastic", D, path);
      y.elastic_bond = read_scalar_attr<double>(c, "elastic_bond", D, path);
      y.rebuilds = read_scalar_attr<unsigned long long>(c, "rebuilds", H5T_NATIVE_ULLONG, path);
      cp.collision_rows = read_scalar_attr<unsigned long long>(c, "collision_rows", H5T_NATIVE_ULLONG, path);
      y.state.x = read_vec<Vec3>(c, "x", D, path);
      y.state.v = read_vec<Vec3>(c, "v", D, path);
      y.state.w = read_vec<Vec3>(c, "w", D, path);
      y.state.active = read_vec<std::uint8_t>(c, "active", H5T_NATIVE_UINT8, path);
      y.shift = read_vec<Vec3>(c, "shift", D, path);
      y.x_at_build = read_vec<Vec3f>(c, "x_at_build", H5T_NATIVE_FLOAT, path);
      y.build_slack = read_scalar_attr<double>(c, "build_slack", D, path);
      // (files before the nineteenth session have none: the next test then measures from a centre of 0, as safe)
      if (exists(c, "drift_sum")) {
        const std::vector<Vec3> d = read_vec<Vec3>(c, "drift_sum", D, path);
        if (d.size() != 1) throw std::runtime_error(path + ": /checkpoint/drift_sum must hold one 3-vector");
        y.drift_sum = d[0];
      }
      if (H5Aexists(c, "drift_plain") > 0) y.drift_plain = read_scalar_attr<double>(c, "drift_plain", D, path) != 0;
      y.pairs.first = read_vec<std::uint32_t>(c, "pairs_first", H5T_NATIVE_UINT32, path);
      y.pairs.second = read_vec<std::uint32_t>(c, "pairs_second", H5T_NATIVE_UINT32, path);
      y.wall_pairs.first = read_vec<std::uint32_t>(c, "wall_pairs_particle", H5T_NATIVE_UINT32, path);
      y.wall_pairs.second = read_vec<std::uint32_t>(c, "wall_pairs_wall", H5T_NATIVE_UINT32, path);
      if (y.pairs.first.size() != y.pairs.second.size() || y.wall_pairs.first.size() != y.wall_pairs.second.size())
        throw std::runtime_error(path + ": /checkpoint: the pair lists differ in length");
      y.pair_history = read_vec<Vec3>(c, "pair_history", D, path);
      y.wall_history = read_vec<Vec3>(c, "wall_history", D, path);
      y.pair_rate = read_vec<Vec3>(c, "pair_rate", D, path);
      y.wall_rate = read_vec<Vec3>(c, "wall_rate", D, path);
      y.bond_state = read_vec<BondState>(c, "bond_state", D, path);
      y.bond_rate = read_vec<BondState>(c, "bond_rate", D, path);
      y.bond_status = read_vec<std::uint8_t>(c, "bond_status", H5T_NATIVE_UINT8, path);
      y.bond_energy = read_vec<double>(c, "bond_energy", D, path);
      y.force = read_vec<Vec3>(c, "force", D, path);
      y.torque = read_vec<Vec3>(c, "torque", D, path);
      y.damping_force = read_vec<Vec3>(c, "damping_force", D, path);
      y.damping_torque = read_vec<Vec3>(c, "damping_torque", D, path);
      if (exists(c, "order")) y.order = read_vec<std::uint32_t>(c, "order", H5T_NATIVE_UINT32, path);
      cp.integrator_state = read_vec<double>(c, "integrator_state", D, path);
      const auto rows = read_vec<std::int64_t>(c, "open_collision_row", H5T_NATIVE_INT64, path);
      const auto a = read_vec<std::int64_t>(c, "open_collision_a", H5T_NATIVE_INT64, path);
      const auto b = read_vec<std::int64_t>(c, "open_collision_b", H5T_NATIVE_INT64, path);
      const auto data = read_vec<double>(c, "open_collision_data", D, path);
      if (a.size() != rows.size() || b.size() != rows.size() || data.size() != rows.size() * kCollisionDoubles)
        throw std::runtime_error(path + ": /checkpoint: the open collisions differ in length");
      for (std::size_t k = 0; k < rows.size(); ++k)
        cp.open_collisions.push_back({unpack_record(a[k], b[k], data.data() + k * kCollisionDoubles), rows[k]});
      H5Gclose(c);
    }
  } catch (...) {
    H5Fclose(f);
    throw;
  }
  H5Fclose(f);
  return s;
}

}  // namespace arkdem
