find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(arkdem_tests
  unit/test_scene_json.cpp
  unit/test_contact_laws.cpp
  unit/test_neighbor.cpp
  unit/test_timestep.cpp
  unit/test_results.cpp
  unit/test_kick.cpp
  unit/test_compact.cpp
  verification/test_free_fall.cpp
  verification/test_impacts.cpp
  verification/test_energy.cpp
  verification/test_threads.cpp
  verification/test_arkode.cpp
  verification/test_bonds.cpp
  verification/test_stability.cpp
  verification/test_oblique.cpp
  verification/test_collisions.cpp
  verification/test_continue.cpp
  verification/test_reorder.cpp
  verification/test_kernel.cpp
  verification/test_begun_steps.cpp
)
target_include_directories(arkdem_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(arkdem_tests PRIVATE ARKDEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(arkdem_tests PRIVATE arkdem::arkdem GTest::gtest_main hdf5::hdf5)
# The whole suite runs at 1 and at 2 OpenMP threads. A test takes as many of ctest's slots as it runs threads
# (PROCESSORS), so `ctest -j 2` on two cores never runs two 2-thread tests at once: oversubscribed, the ARKODE
# tests (thousands of short parallel regions) waited on the other test's threads at every region, 150-190 s for
# one test instead of 1-3 s.
foreach(nt 1 2)
  gtest_discover_tests(arkdem_tests TEST_PREFIX "threads${nt}." DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 300 PROCESSORS ${nt} ENVIRONMENT "OMP_NUM_THREADS=${nt};OMP_WAIT_POLICY=passive")
endforeach()

add_executable(arkdem_cli_tests cli/test_bad_input.cpp cli/test_run_control.cpp)
target_include_directories(arkdem_cli_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(arkdem_cli_tests PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json hdf5::hdf5)
target_compile_definitions(arkdem_cli_tests PRIVATE ARKDEM_EXE="$<TARGET_FILE:arkdem>"
                                                   ARKDEM_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
add_dependencies(arkdem_cli_tests arkdem)
# (the arkdem runs they start use every core: OpenMP's default)
gtest_discover_tests(arkdem_cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 PROCESSORS 2)

# Serial and 2-rank MPI give the same critical-step table (only when arkdem was built with MPI).
if(ARKDEM_MPI AND MPI_C_FOUND AND MPIEXEC_EXECUTABLE)
  add_test(NAME cli.MpiStudySameAsSerial
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/mpi_study.sh $<TARGET_FILE:arkdem> ${MPIEXEC_EXECUTABLE})
  # Open MPI's own allocations show as leaks under the asan preset: leak detection off for this test only.
  set_tests_properties(cli.MpiStudySameAsSerial PROPERTIES TIMEOUT 120 PROCESSORS 2 ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0")
endif()
