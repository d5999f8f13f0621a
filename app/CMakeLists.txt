pkg_check_modules(EDIT REQUIRED IMPORTED_TARGET libedit)
# The dashboard (twinguard serve): cpp-httplib, Debian's libcpp-httplib-dev.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
# Its page, compiled in (app/web_assets.h).
set(web_files ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html ${CMAKE_CURRENT_SOURCE_DIR}/web/app.js ${CMAKE_CURRENT_SOURCE_DIR}/web/style.css)
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/web
          -P ${CMAKE_SOURCE_DIR}/cmake/embed_web.cmake
  DEPENDS ${web_files} ${CMAKE_SOURCE_DIR}/cmake/embed_web.cmake
  COMMENT "Embedding the dashboard's page")
add_library(tg_dashboard STATIC live_run.cpp dashboard.cpp ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
target_include_directories(tg_dashboard PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tg_dashboard PUBLIC tg_script tg_render PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
                      PRIVATE twinguard_warnings twinguard_sanitize)
add_executable(twinguard main.cpp cli.cpp repl.cpp)
target_link_libraries(twinguard PRIVATE tg_dashboard tg_script tg_render PkgConfig::EDIT CLI11::CLI11 twinguard_warnings twinguard_sanitize)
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
