cmake_minimum_required(VERSION 3.22)
project(relume VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
add_compile_options(-Wall -Wextra)
# GCC 12 reports false -Wrestrict positives inside libstdc++ string concatenation (GCC PR 105329).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-Wno-restrict)
endif()

find_package(Threads REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs highgui calib3d)
find_package(yaml-cpp REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(assimp REQUIRED)
find_package(Ceres REQUIRED)

# Optional hardware back-ends: their nodes are built only when the packages are present.
include(CheckIncludeFileCXX)
check_include_file_cxx(linux/videodev2.h RELUME_HAVE_V4L2_HEADERS)
option(RELUME_WITH_V4L2 "Build the V4L2 capture node" ${RELUME_HAVE_V4L2_HEADERS})
pkg_check_modules(LIBCAMERA IMPORTED_TARGET libcamera)
option(RELUME_WITH_LIBCAMERA "Build the libcamera capture node" ${LIBCAMERA_FOUND})
# The viewer is the only user of X11 (it checks the display before HighGUI, which aborts without
# one); a headless rig builds without it.
find_package(X11)
option(RELUME_WITH_VIEWER "Build the viewer node (needs X11)" ${X11_FOUND})
message(STATUS "relume: V4L2 node ${RELUME_WITH_V4L2}, libcamera node ${RELUME_WITH_LIBCAMERA}, "
               "viewer node ${RELUME_WITH_VIEWER}")

# ---- lib/: algorithms, no graph knowledge except lib/graph itself ----
add_library(relume_lib STATIC
  lib/eval/scoring.cpp
  lib/geometry/embree_scene.cpp
  lib/geometry/frame_tracker.cpp
  lib/geometry/mesh_icp.cpp
  lib/geometry/mesh_io.cpp
  lib/geometry/pixel_rays.cpp
  lib/geometry/primitive_meshes.cpp
  lib/geometry/relocalizer.cpp
  lib/geometry/surface_sampler.cpp
  lib/geometry/trajectory_metrics.cpp
  lib/graph/executor.cpp
  lib/illum/illumination_field.cpp
  lib/illum/illumination_learner.cpp
  lib/illum/local_model.cpp
  lib/illum/model_file.cpp
  lib/illum/model_grid.cpp
  lib/illum/model_replay.cpp
  lib/illum/model_store.cpp
  lib/illum/rls.cpp
  lib/illum/voxel_volume.cpp
  lib/graph/graph.cpp
  lib/graph/launch_file.cpp
  lib/graph/message_queue.cpp
  lib/graph/node.cpp
  lib/graph/node_registry.cpp
  lib/graph/param.cpp
  lib/graph/port.cpp
  lib/graph/process_setup.cpp
  lib/io/calibration_io.cpp
  lib/render/ar_renderer.cpp
  lib/render/ar_scene.cpp
  lib/render/compositor.cpp
  lib/render/denoiser.cpp
  lib/render/differential_renderer.cpp
  lib/render/sim_path_tracer.cpp
  lib/render/sim_scene.cpp
  lib/render/distant_radiance.cpp
  lib/render/hdr_fit.cpp
  lib/render/material.cpp
  lib/render/virtual_scene.cpp
  lib/io/camera_response.cpp
  lib/io/color_linearizer.cpp
  lib/io/image_file.cpp
  lib/io/pixel_formats.cpp
  lib/io/rgbd_dataset.cpp
  lib/io/test_pattern.cpp
  lib/io/tum_writer.cpp
  msgs/image_msg.cpp
  msgs/pose_stamped.cpp
)
# The lockstep replay must agree to the bit with the one-model-at-a-time definition: no fused
# multiply-adds (on a target with FMA, GCC would fuse some and not others). Its lane vectors
# are wider than SSE2 registers, which only changes how they would be passed, never done here.
set_source_files_properties(lib/illum/model_replay.cpp PROPERTIES
  COMPILE_OPTIONS "-ffp-contract=off;-Wno-psabi")
target_include_directories(relume_lib PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(relume_lib PUBLIC
  embree TBB::tbb Ceres::ceres assimp::assimp ${OpenCV_LIBS} yaml-cpp Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)
target_include_directories(relume_lib PUBLIC ${OpenCV_INCLUDE_DIRS})

# ---- nodes/: one folder per node; an object library keeps their registrations ----
set(RELUME_NODE_SOURCES
  nodes/ar_renderer/ar_renderer.cpp
  nodes/dataset_replay/dataset_replay.cpp
  nodes/illumination_learner/illumination_learner.cpp
  nodes/image_writer/image_writer.cpp
  nodes/pose_tracker/pose_tracker.cpp
  nodes/raycaster/raycaster.cpp
  nodes/recorder/recorder.cpp
  nodes/sim_camera/sim_camera.cpp
  nodes/test_pattern_camera/test_pattern_camera.cpp
  nodes/trajectory_writer/trajectory_writer.cpp
  nodes/virtual_scene_loader/virtual_scene_loader.cpp
)
if(RELUME_WITH_V4L2)
  target_sources(relume_lib PRIVATE lib/io/v4l2_capture.cpp)
  list(APPEND RELUME_NODE_SOURCES nodes/v4l2_camera/v4l2_camera.cpp)
endif()
if(RELUME_WITH_LIBCAMERA)
  target_sources(relume_lib PRIVATE lib/io/libcamera_capture.cpp)
  target_link_libraries(relume_lib PUBLIC PkgConfig::LIBCAMERA)
  list(APPEND RELUME_NODE_SOURCES nodes/libcamera_camera/libcamera_camera.cpp)
endif()
if(RELUME_WITH_VIEWER)
  target_sources(relume_lib PRIVATE lib/io/display.cpp)
  target_link_libraries(relume_lib PUBLIC X11::X11)
  list(APPEND RELUME_NODE_SOURCES nodes/viewer/viewer.cpp)
endif()
add_library(relume_nodes OBJECT ${RELUME_NODE_SOURCES})
target_link_libraries(relume_nodes PUBLIC relume_lib)

# ---- apps/relume: the CLI ----
add_library(relume_cli STATIC apps/relume/cli.cpp apps/relume/evaluate.cpp)
target_link_libraries(relume_cli PUBLIC relume_lib CLI11::CLI11)
add_executable(relume apps/relume/main.cpp)
target_link_libraries(relume PRIVATE relume_cli relume_nodes)

# ---- tests/ and bench/ ----
enable_testing()
include(GoogleTest)
add_subdirectory(tests)
add_subdirectory(bench)
