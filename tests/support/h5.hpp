// Reading result files in tests (HDF5 C API): shapes, whole datasets, strings.
#pragma once
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace arkdem::test {

// Unique per process: the suite runs at 1 and 2 threads in parallel.
inline std::string temp_file(const std::string& name) {
  return (std::filesystem::temp_directory_path() / (std::to_string(getpid()) + "_" + name)).string();
}

inline std::vector<hsize_t> dims_of(hid_t f, const char* name) {
  const hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
  EXPECT_GE(d, 0) << name;
  if (d < 0) return {};
  const hid_t sp = H5Dget_space(d);
  std::vector<hsize_t> dims(H5Sget_simple_extent_ndims(sp));
  H5Sget_simple_extent_dims(sp, dims.data(), nullptr);
  H5Sclose(sp); H5Dclose(d);
  return dims;
}
template <class T>
std::vector<T> read_all(hid_t f, const char* name, hid_t mem_type) {
  const std::vector<hsize_t> dims = dims_of(f, name);
  if (dims.empty() && H5Lexists(f, name, H5P_DEFAULT) <= 0) return {};
  std::size_t n = 1;
  for (auto x : dims) n *= x;
  std::vector<T> v(n);
  const hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
  if (n) EXPECT_GE(H5Dread(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0) << name;
  H5Dclose(d);
  return v;
}
inline std::vector<double> read_doubles(hid_t f, const char* name) { return read_all<double>(f, name, H5T_NATIVE_DOUBLE); }
inline std::vector<std::int64_t> read_int64s(hid_t f, const char* name) { return read_all<std::int64_t>(f, name, H5T_NATIVE_INT64); }
inline std::string read_string(hid_t f, const char* name) {
  const hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
  const hid_t t = H5Dget_type(d);
  char* p = nullptr;
  H5Dread(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, &p);
  std::string s = p ? p : "";
  H5free_memory(p);
  H5Tclose(t); H5Dclose(d);
  return s;
}
inline std::string read_string_attr(hid_t f, const char* name) {
  const hid_t a = H5Aopen(f, name, H5P_DEFAULT);
  const hid_t t = H5Aget_type(a);
  char* p = nullptr;
  H5Aread(a, t, &p);
  std::string s = p ? p : "";
  H5free_memory(p);
  H5Tclose(t); H5Aclose(a);
  return s;
}

}  // namespace arkdem::test
