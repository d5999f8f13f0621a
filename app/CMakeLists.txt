pkg_check_modules(EDIT REQUIRED IMPORTED_TARGET libedit)
add_executable(twinguard main.cpp cli.cpp repl.cpp)
target_link_libraries(twinguard PRIVATE tg_script tg_render PkgConfig::EDIT CLI11::CLI11 twinguard_warnings twinguard_sanitize)
target_compile_definitions(twinguard PRIVATE
  TWINGUARD_VERSION="${PROJECT_VERSION}"
  TWINGUARD_DEFAULT_ROOT="${TWINGUARD_ROOT}"
  TWINGUARD_BULLET_VERSION="${BULLET_VERSION}"
  TWINGUARD_EIGEN_VERSION="${Eigen3_VERSION}")
# The binary sits at the top of the build folder, where the README's commands expect it.
set_target_properties(twinguard PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
