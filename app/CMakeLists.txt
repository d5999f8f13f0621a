pkg_check_modules(EDIT REQUIRED IMPORTED_TARGET libedit)
add_executable(twinguard main.cpp cli.cpp repl.cpp)
target_link_libraries(twinguard PRIVATE tg_script tg_render PkgConfig::EDIT CLI11::CLI11 twinguard_warnings twinguard_sanitize)
target_compile_definitions(twinguard PRIVATE
  TWINGUARD_VERSION="${PROJECT_VERSION}"
  TWINGUARD_DEFAULT_ROOT="${TWINGUARD_ROOT}"
  TWINGUARD_BULLET_VERSION="${BULLET_VERSION}"
  TWINGUARD_EIGEN_VERSION="${Eigen3_VERSION}")
# MPI scale-out (app/mpi_backend.h): on by default when Open MPI is found.
option(TWINGUARD_MPI "Build the MPI backend of optimize, sweep and campaign" ON)
if(TWINGUARD_MPI)
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    target_sources(twinguard PRIVATE mpi_backend.cpp)
    target_link_libraries(twinguard PRIVATE MPI::MPI_CXX)
    target_compile_definitions(twinguard PRIVATE TWINGUARD_HAVE_MPI=1)
    set(TWINGUARD_HAVE_MPI ON CACHE INTERNAL "")
  else()
    message(STATUS "MPI not found (apt install libopenmpi-dev openmpi-bin): twinguard is built without it")
    set(TWINGUARD_HAVE_MPI OFF CACHE INTERNAL "")
  endif()
else()
  set(TWINGUARD_HAVE_MPI OFF CACHE INTERNAL "")
endif()
# The binary sits at the top of the build folder, where the README's commands expect it.
set_target_properties(twinguard PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
