# One static library per layer; each links only the layers DESIGN.md allows below it.
function(twinguard_layer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(tg_${name} STATIC ${ARG_SOURCES})
  target_include_directories(tg_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(tg_${name} PUBLIC ${ARG_DEPS} PRIVATE twinguard_warnings twinguard_sanitize)
endfunction()

twinguard_layer(core
  SOURCES core/types.cpp core/error.cpp core/clock.cpp core/json.cpp core/heap.cpp core/module.cpp core/cpu.cpp
  DEPS Eigen3::Eigen ${CMAKE_DL_LIBS})
target_link_libraries(tg_core PRIVATE nlohmann_json::nlohmann_json)

twinguard_layer(model
  SOURCES model/robot_model.cpp model/urdf_loader.cpp model/mesh_loader.cpp model/kinematic_tree.cpp model/bvh.cpp
  DEPS tg_core PkgConfig::URDFDOM PkgConfig::TINYXML PkgConfig::ASSIMP PkgConfig::BULLET)

pkg_check_modules(QHULL_R REQUIRED IMPORTED_TARGET qhull_r)
twinguard_layer(geometry
  SOURCES geometry/volume.cpp geometry/distance.cpp geometry/hull.cpp geometry/quickhull.cpp geometry/fit_volume.cpp geometry/tracker.cpp
  DEPS tg_core PkgConfig::QHULL_R)

twinguard_layer(world
  SOURCES world/model.cpp world/human.cpp world/state.cpp world/joint_servo.cpp world/link_volumes.cpp world/proximity.cpp world/self_collision.cpp
  DEPS tg_core tg_model tg_geometry PkgConfig::BULLET)

# Headless rendering: EGL + desktop OpenGL (GLVND), no X.
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
twinguard_layer(render
  SOURCES render/gl_context.cpp render/scene.cpp render/renderer.cpp render/depth_raster.cpp
  DEPS tg_core OpenGL::OpenGL OpenGL::EGL)

twinguard_layer(sensors
  SOURCES sensors/depth_noise.cpp sensors/faults.cpp sensors/camera.cpp
  DEPS tg_core tg_render)

twinguard_layer(perception
  SOURCES perception/clustering.cpp perception/pipeline.cpp perception/voxel_grid.cpp
  DEPS tg_core tg_geometry)

twinguard_layer(control
  SOURCES control/motion.cpp control/solver.cpp control/qp.cpp control/controller.cpp control/ssm.cpp
  DEPS tg_core tg_model)

# Only OpenCV's core and imgproc (drawing): imgcodecs drags in a hundred libraries at start-up.
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
twinguard_layer(report
  SOURCES report/plot.cpp report/csv.cpp report/png.cpp report/video.cpp report/record.cpp report/markdown.cpp
  DEPS tg_core opencv_core opencv_imgproc PkgConfig::PNG ${CMAKE_DL_LIBS})
target_include_directories(tg_report SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

# Video files: OpenCV's videoio in a module loaded on demand (it costs 0.2 s of start-up).
find_package(OpenCV REQUIRED COMPONENTS core videoio)
add_library(tg_video MODULE report/video_module.cpp)
target_link_libraries(tg_video PRIVATE opencv_core opencv_videoio twinguard_warnings twinguard_sanitize)
target_include_directories(tg_video SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
set_target_properties(tg_video PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_compile_definitions(tg_report PRIVATE TG_VIDEO_MODULE="${CMAKE_BINARY_DIR}/libtg_video.so")
add_dependencies(tg_report tg_video)

# Recorded data in: depth PNGs with JSON intrinsics, trajectories, and PCD clouds through PCL's
# IO, which lives in a module loaded on first use (it links VTK: 60 libraries at start-up), with
# PCL's plane segmentation (SACSegmentation) for the floor and walls of recorded rooms.
twinguard_layer(recorded
  SOURCES recorded/recorded.cpp recorded/perceive.cpp recorded/overlay.cpp
  DEPS tg_core tg_geometry tg_perception tg_report opencv_core opencv_imgproc ${CMAKE_DL_LIBS})
target_include_directories(tg_recorded SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
pkg_check_modules(PCL_IO REQUIRED IMPORTED_TARGET pcl_io pcl_segmentation pcl_sample_consensus)
add_library(tg_pcl_io MODULE recorded/pcl_module.cpp)
target_link_libraries(tg_pcl_io PRIVATE PkgConfig::PCL_IO twinguard_warnings twinguard_sanitize)
set_target_properties(tg_pcl_io PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_compile_definitions(tg_recorded PRIVATE TG_PCL_MODULE="${CMAKE_BINARY_DIR}/libtg_pcl_io.so")
add_dependencies(tg_recorded tg_pcl_io)

# The twin's step: the chain from the cameras to the joints, one function of timed stages.
twinguard_layer(twin
  SOURCES twin/object_id.cpp twin/snapshot.cpp twin/twin.cpp twin/view.cpp twin/watchdog.cpp
  DEPS tg_core tg_world tg_render tg_sensors tg_perception tg_control tg_report)

twinguard_layer(tuning
  SOURCES tuning/criteria.cpp tuning/metrics.cpp tuning/episode.cpp
  DEPS tg_core tg_twin Threads::Threads)

twinguard_layer(script
  SOURCES script/params.cpp script/lua_support.cpp script/bind_scene.cpp
          script/bind_world.cpp script/bind_human.cpp script/bind_geometry.cpp script/bind_control.cpp script/bind_tuning.cpp script/bind_render.cpp script/bind_perception.cpp script/bind_report.cpp script/interrupt.cpp script/runtime.cpp
  DEPS tg_core tg_model tg_geometry tg_world tg_control tg_twin tg_tuning tg_report tg_render tg_sensors tg_perception tg_recorded PkgConfig::LUA Threads::Threads)
target_compile_definitions(tg_script PRIVATE TWINGUARD_VERSION="${PROJECT_VERSION}")
