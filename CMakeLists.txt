cmake_minimum_required(VERSION 3.25)
project(arkdem VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
option(ARKDEM_NATIVE "Compile with -march=native (not portable)" OFF)
option(ARKDEM_BUILD_TESTS "Build the test suite" ON)

find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SUNDIALS 6.4 REQUIRED COMPONENTS arkode nvecserial)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_path(SPECTRA_INCLUDE_DIR Spectra/SymEigsSolver.h REQUIRED)

# The default scene is embedded in the binary so the main job needs no file.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/scenes/default.json ARKDEM_DEFAULT_SCENE)
configure_file(cmake/default_scene.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/arkdem/default_scene.hpp @ONLY)
configure_file(cmake/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/arkdem/version.hpp @ONLY)

add_library(arkdem_lib
  src/scene_json.cpp
  src/contact/pair_params.cpp
  src/contact/damping_calibration.cpp
  src/neighbor/cell_grid.cpp
  src/neighbor/compact.cpp
  src/neighbor/reorder.cpp
  src/rhs.cpp
  src/system_order.cpp
  src/integrators/verlet.cpp
  src/integrators/kick.cpp
  src/integrators/factory.cpp
  src/integrators/methods.cpp
  src/integrators/nvector_dem.cpp
  src/integrators/arkode_erk.cpp
  src/timestep.cpp
  src/analysis/eigen.cpp
  src/analysis/critical_step.cpp
  src/simulator.cpp
  src/io/result_writer.cpp
  src/io/collisions.cpp
  src/io/xdmf.cpp
)
add_library(arkdem::arkdem ALIAS arkdem_lib)
set_target_properties(arkdem_lib PROPERTIES OUTPUT_NAME arkdem)
target_include_directories(arkdem_lib PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>)
target_link_libraries(arkdem_lib PUBLIC OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json SUNDIALS::arkode SUNDIALS::nvecserial
                                  PRIVATE hdf5::hdf5 Eigen3::Eigen)
target_include_directories(arkdem_lib PRIVATE ${SPECTRA_INCLUDE_DIR})
target_compile_options(arkdem_lib PUBLIC -fno-math-errno -ffp-contract=off -Wno-psabi PRIVATE -Wall -Wextra)
if(ARKDEM_NATIVE)
  target_compile_options(arkdem_lib PRIVATE -march=native)
endif()

add_executable(arkdem apps/arkdem/main.cpp)
target_link_libraries(arkdem PRIVATE arkdem::arkdem CLI11::CLI11)
# Optional: `mpirun -n K arkdem study ...` deals the study's cases out over MPI ranks (Open MPI).
option(ARKDEM_MPI "Spread study cases over MPI ranks when MPI is found" ON)
if(ARKDEM_MPI)
  find_package(MPI COMPONENTS C)
  if(MPI_C_FOUND)
    target_compile_definitions(arkdem PRIVATE ARKDEM_HAVE_MPI)
    target_link_libraries(arkdem PRIVATE MPI::MPI_C)
  endif()
endif()
target_compile_options(arkdem PRIVATE -Wall -Wextra)

option(ARKDEM_BUILD_BENCHMARKS "Build the Google Benchmark micro-benchmarks" ON)
if(ARKDEM_BUILD_BENCHMARKS)
  # the cores' cache-line round trip, printed by studies/performance/liggghts_compare.sh (no dependencies)
  find_package(Threads REQUIRED)
  add_executable(arkdem_core_latency benchmarks/core_latency.cpp)
  target_link_libraries(arkdem_core_latency PRIVATE Threads::Threads)
  target_compile_options(arkdem_core_latency PRIVATE -Wall -Wextra)
  set_target_properties(arkdem_core_latency PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/benchmarks)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_executable(arkdem_micro benchmarks/micro.cpp)
    target_link_libraries(arkdem_micro PRIVATE arkdem::arkdem benchmark::benchmark)
    set_target_properties(arkdem_micro PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/benchmarks)
  endif()
endif()

if(ARKDEM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
