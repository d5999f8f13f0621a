find_package(GTest REQUIRED)
include(GoogleTest)

# Data checked against lives beside the project (../shared); tests skip when it is absent.
get_filename_component(TWINGUARD_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" ABSOLUTE)

# Sanitized builds (ASan, UBSan; the fuzz build also counts coverage) run the end-to-end tests
# several times slower: the campaign test takes about 380 s there against 40 s in Release.
if(TWINGUARD_SANITIZE OR TWINGUARD_FUZZ)
  set(TWINGUARD_TEST_TIMEOUT 900)
else()
  set(TWINGUARD_TEST_TIMEOUT 300)
endif()

# COST: CTest starts costlier tests first (the command tests that run whole episodes), so that
# the longest ones do not run alone at the end.
function(twinguard_test name)
  cmake_parse_arguments(ARG "" "COST" "ENVIRONMENT" ${ARGN})
  if(NOT ARG_COST)
    set(ARG_COST 0)
  endif()
  set(ARGN ${ARG_UNPARSED_ARGUMENTS})
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE tg_script GTest::gtest GTest::gtest_main twinguard_warnings twinguard_sanitize)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests ${CMAKE_SOURCE_DIR}/app)
  target_compile_definitions(${name} PRIVATE
    TWINGUARD_ROOT_DIR="${CMAKE_SOURCE_DIR}"
    TWINGUARD_SHARED_DIR="${TWINGUARD_SHARED_DIR}"
    TWINGUARD_BINARY="$<TARGET_FILE:twinguard>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT ${TWINGUARD_TEST_TIMEOUT} COST ${ARG_COST} ENVIRONMENT "${ARG_ENVIRONMENT}")
endfunction()

twinguard_test(core_test core/json_test.cpp core/types_test.cpp layering_test.cpp)
twinguard_test(model_test model/urdf_loader_test.cpp model/robots_test.cpp model/kinematics_test.cpp model/drake_check_test.cpp model/bvh_test.cpp)
twinguard_test(geometry_test geometry/distance_test.cpp geometry/hull_fit_test.cpp geometry/tracker_test.cpp)
# FCL is a test-only oracle; its pkg-config flags carry -std=c++11, so only its paths are used.
pkg_check_modules(FCL REQUIRED fcl)
twinguard_test(fcl_oracle_test geometry/fcl_oracle_test.cpp)
target_include_directories(fcl_oracle_test SYSTEM PRIVATE ${FCL_INCLUDE_DIRS})
target_link_libraries(fcl_oracle_test PRIVATE ${FCL_LINK_LIBRARIES})
twinguard_test(world_test world/model_test.cpp world/state_test.cpp world/proximity_test.cpp world/human_test.cpp world/self_collision_test.cpp world/joint_servo_test.cpp)
# Mesa's llvmpipe keeps allocations in JIT-compiled code that LeakSanitizer reports as leaks
# without a module to suppress by: leak checking is off for this one binary.
twinguard_test(render_test render/renderer_test.cpp render/human_render_test.cpp ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0")
target_link_libraries(render_test PRIVATE tg_render)
twinguard_test(sensors_test sensors/depth_noise_test.cpp sensors/faults_test.cpp ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0")
target_link_libraries(sensors_test PRIVATE tg_sensors)
# PCL is the clustering reference of the tests (and benchmarks) only.
pkg_check_modules(PCL_REF REQUIRED IMPORTED_TARGET pcl_segmentation pcl_search pcl_kdtree pcl_common)
twinguard_test(perception_test perception/clustering_test.cpp perception/perception_scene_test.cpp perception/self_filter_test.cpp
               perception/voxel_grid_test.cpp
               ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0")
target_link_libraries(perception_test PRIVATE tg_perception PkgConfig::PCL_REF)
# Recorded data through the PCL IO module: no PCL linked into this binary itself.
twinguard_test(recorded_test perception/recorded_test.cpp perception/recorded_cloud_test.cpp)
twinguard_test(control_test control/controller_test.cpp control/qp_test.cpp)
twinguard_test(ssm_test control/ssm_test.cpp)
# NLopt (libnlopt-dev) is the QP's reference of the tests and benchmarks only.
find_package(NLopt CONFIG QUIET)
if(NLopt_FOUND)
  twinguard_test(qp_nlopt_test control/qp_nlopt_test.cpp)
  target_link_libraries(qp_nlopt_test PRIVATE NLopt::nlopt)
else()
  message(WARNING "NLopt not found (apt install libnlopt-dev): the QP's cross-check against NLopt is not built")
endif()
# Counting mallocs replaces malloc in that binary, which the sanitizers' runtime also does.
if(NOT TWINGUARD_SANITIZE AND NOT TWINGUARD_FUZZ)
  twinguard_test(no_alloc_test control/no_alloc_test.cpp)
endif()
twinguard_test(tuning_test tuning/criteria_test.cpp tuning/episode_test.cpp tuning/metrics_test.cpp)
# The twin's step; rendering through llvmpipe (see render_test on leak checking).
twinguard_test(twin_test twin/twin_test.cpp ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0" COST 50)
add_dependencies(twin_test twinguard)
# The perception watchdog under camera faults; rendering through llvmpipe (as twin_test).
twinguard_test(watchdog_test twin/watchdog_test.cpp ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0")
twinguard_test(script_test script/params_test.cpp report/record_test.cpp report/plot_test.cpp script/runtime_test.cpp script/options_test.cpp)
twinguard_test(app_test app/cli_test.cpp app/command_test.cpp ${CMAKE_SOURCE_DIR}/app/cli.cpp COST 100)
target_link_libraries(app_test PRIVATE CLI11::CLI11)
add_dependencies(app_test twinguard)
# The MPI backend through mpirun on this machine (built when twinguard has MPI).
if(TWINGUARD_HAVE_MPI)
  twinguard_test(mpi_test app/mpi_test.cpp COST 150)
  add_dependencies(mpi_test twinguard)
  if(TWINGUARD_SANITIZE OR TWINGUARD_FUZZ)
    # Whole GA runs and campaigns under the sanitizers take minutes each: the sanitized suite
    # runs the small cases, the Release suite all of them.
    target_compile_definitions(mpi_test PRIVATE TWINGUARD_SANITIZED_BUILD=1)
  endif()
endif()
# The dashboard at the HTTP level, in this process (twinguard serve).
# Mesa (llvmpipe) leaves a few allocations at exit, as in the other rendering tests.
twinguard_test(serve_test app/serve_test.cpp COST 120 ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0")
target_link_libraries(serve_test PRIVATE tg_dashboard)
add_dependencies(serve_test twinguard)
# The dashboard in a real browser: headless Chromium through python3-selenium (skipped, exit 77,
# where they are missing). Not in the sanitized builds: serve_test covers the server there.
# Debian's python3 (the one python3-selenium installs into), not another one first on PATH.
find_program(TWINGUARD_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT TWINGUARD_PYTHON)
  find_program(TWINGUARD_PYTHON NAMES python3)
endif()
if(TWINGUARD_PYTHON AND NOT (TWINGUARD_SANITIZE OR TWINGUARD_FUZZ))
  add_test(NAME Dashboard.InHeadlessChromium
           COMMAND ${TWINGUARD_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/app/dashboard_browser_test.py $<TARGET_FILE:twinguard>)
  set_tests_properties(Dashboard.InHeadlessChromium PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 COST 150)
endif()
# The longest test of the suite, started first.
twinguard_test(campaign_test app/campaign_test.cpp COST 200)
add_dependencies(campaign_test twinguard)

if(TWINGUARD_BENCHMARKS)
  add_subdirectory(bench)
endif()
