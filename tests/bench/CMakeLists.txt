find_package(benchmark REQUIRED)
add_executable(world_bench world_bench.cpp)
target_link_libraries(world_bench PRIVATE tg_world benchmark::benchmark twinguard_warnings twinguard_sanitize)
target_include_directories(world_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_compile_definitions(world_bench PRIVATE TWINGUARD_ROOT_DIR="${CMAKE_SOURCE_DIR}"
  TWINGUARD_SHARED_DIR="${TWINGUARD_SHARED_DIR}")

add_executable(geometry_bench geometry_bench.cpp)
target_link_libraries(geometry_bench PRIVATE tg_world benchmark::benchmark ${FCL_LINK_LIBRARIES} twinguard_warnings twinguard_sanitize)
target_include_directories(geometry_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_include_directories(geometry_bench SYSTEM PRIVATE ${FCL_INCLUDE_DIRS})
target_compile_definitions(geometry_bench PRIVATE TWINGUARD_ROOT_DIR="${CMAKE_SOURCE_DIR}"
  TWINGUARD_SHARED_DIR="${TWINGUARD_SHARED_DIR}")

add_executable(control_bench control_bench.cpp)
target_link_libraries(control_bench PRIVATE tg_twin benchmark::benchmark twinguard_warnings twinguard_sanitize)
if(NLopt_FOUND)  # the QP's reference (tests/CMakeLists.txt finds it)
  target_link_libraries(control_bench PRIVATE NLopt::nlopt)
  target_compile_definitions(control_bench PRIVATE TWINGUARD_HAVE_NLOPT=1)
endif()
target_include_directories(control_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_compile_definitions(control_bench PRIVATE TWINGUARD_ROOT_DIR="${CMAKE_SOURCE_DIR}"
  TWINGUARD_SHARED_DIR="${TWINGUARD_SHARED_DIR}")

add_executable(tuning_bench tuning_bench.cpp)
target_link_libraries(tuning_bench PRIVATE tg_script benchmark::benchmark twinguard_warnings twinguard_sanitize)
target_compile_definitions(tuning_bench PRIVATE TWINGUARD_ROOT_DIR="${CMAKE_SOURCE_DIR}")

add_executable(render_bench render_bench.cpp)
target_link_libraries(render_bench PRIVATE tg_script benchmark::benchmark twinguard_warnings twinguard_sanitize)
target_compile_definitions(render_bench PRIVATE TWINGUARD_ROOT_DIR="${CMAKE_SOURCE_DIR}")

add_executable(perception_bench perception_bench.cpp)
target_link_libraries(perception_bench PRIVATE tg_script tg_perception PkgConfig::PCL_REF benchmark::benchmark twinguard_warnings twinguard_sanitize)
target_compile_definitions(perception_bench PRIVATE TWINGUARD_ROOT_DIR="${CMAKE_SOURCE_DIR}")

add_executable(json_bench json_bench.cpp)
target_link_libraries(json_bench PRIVATE tg_core benchmark::benchmark twinguard_warnings twinguard_sanitize)
