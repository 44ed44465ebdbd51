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

# Sanitizer builds (scripts/sanitize.sh): RELUME_SANITIZE=address,undefined or thread applies to
# every target. A UBSan report fails the test that triggered it instead of scrolling past.
set(RELUME_SANITIZE "" CACHE STRING "Sanitizers for every target: address,undefined | thread")
if(RELUME_SANITIZE)
  add_compile_options(-fsanitize=${RELUME_SANITIZE} -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${RELUME_SANITIZE})
  if(RELUME_SANITIZE MATCHES "undefined")
    add_compile_options(-fno-sanitize-recover=undefined)
  endif()
endif()
# libFuzzer harnesses (fuzz/run.sh), with clang: every library is instrumented for coverage.
option(RELUME_FUZZ "Build the libFuzzer harnesses in fuzz/ (needs clang)" OFF)
option(RELUME_BUILD_TESTS "Build tests/ and bench/" ON)
if(RELUME_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "RELUME_FUZZ needs clang (CXX=clang++-14); this is ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Threads REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs highgui calib3d)
find_package(yaml-cpp REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)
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
# ROS 1 bags: Debian's rosbag_storage, tf2 and message headers, found directly (their CMake
# configs need catkin). Debian installs pluginlib and its dependencies (ROS 2 packages, which
# rosbag's header includes) one folder deeper than the others.
set(RELUME_ROSBAG_FOUND ON)
set(RELUME_ROSBAG_INCLUDE_DIRS "")
foreach(header rosbag/bag.h sensor_msgs/Image.h geometry_msgs/PoseStamped.h
        tf2_msgs/TFMessage.h tf2/buffer_core.h pluginlib/class_loader.hpp
        class_loader/multi_library_class_loader.hpp rcpputils/shared_library.hpp
        rcutils/shared_library.h ament_index_cpp/get_package_prefix.hpp)
  string(MAKE_C_IDENTIFIER "RELUME_ROS_INC_${header}" var)
  string(REGEX REPLACE "/.*" "" package "${header}")
  find_path(${var} ${header} PATH_SUFFIXES ${package})
  if(${var})
    list(APPEND RELUME_ROSBAG_INCLUDE_DIRS ${${var}})
  else()
    set(RELUME_ROSBAG_FOUND OFF)
  endif()
endforeach()
set(RELUME_ROSBAG_LIBRARIES "")
foreach(lib rosbag_storage roslz4 roscpp_serialization rostime cpp_common console_bridge tf2
        boost_filesystem)
  find_library(RELUME_ROS_LIB_${lib} ${lib})
  if(RELUME_ROS_LIB_${lib})
    list(APPEND RELUME_ROSBAG_LIBRARIES ${RELUME_ROS_LIB_${lib}})
  else()
    set(RELUME_ROSBAG_FOUND OFF)
  endif()
endforeach()
list(REMOVE_DUPLICATES RELUME_ROSBAG_INCLUDE_DIRS)
option(RELUME_WITH_ROSBAG "Build the ROS 1 bag nodes" ${RELUME_ROSBAG_FOUND})
# ROS 2 topics over Fast DDS: the library, and fastddsgen to generate the types from msgs/ros2.
find_package(fastrtps QUIET)
find_package(fastcdr QUIET)
find_program(RELUME_FASTDDSGEN fastddsgen)
if(fastrtps_FOUND AND fastcdr_FOUND AND RELUME_FASTDDSGEN)
  set(RELUME_DDS_FOUND ON)
else()
  set(RELUME_DDS_FOUND OFF)
endif()
option(RELUME_WITH_DDS "Build the Fast DDS bridge nodes" ${RELUME_DDS_FOUND})
# Mesh fusion (TSDF) through Open3D.
find_package(Open3D QUIET)
option(RELUME_WITH_OPEN3D "Build mesh fusion (relume fuse, the mesh_fusion node)" ${Open3D_FOUND})
# PCL (point-cloud files, outlier removal), found directly: its CMake config also looks for the
# whole of VTK, which fails on Debian 12 without MPI's development files, and relume uses none of
# VTK.
set(RELUME_PCL_FOUND ON)
find_path(RELUME_PCL_INCLUDE_DIR pcl/point_types.h PATH_SUFFIXES pcl-1.13 pcl-1.12)
if(NOT RELUME_PCL_INCLUDE_DIR)
  set(RELUME_PCL_FOUND OFF)
endif()
set(RELUME_PCL_LIBRARIES "")
foreach(lib pcl_io pcl_io_ply pcl_filters pcl_search pcl_kdtree pcl_octree pcl_common)
  find_library(RELUME_PCL_LIB_${lib} ${lib})
  if(RELUME_PCL_LIB_${lib})
    list(APPEND RELUME_PCL_LIBRARIES ${RELUME_PCL_LIB_${lib}})
  else()
    set(RELUME_PCL_FOUND OFF)
  endif()
endforeach()
find_path(RELUME_FLANN_INCLUDE_DIR flann/flann.hpp)
if(NOT RELUME_FLANN_INCLUDE_DIR)
  set(RELUME_PCL_FOUND OFF)
endif()
option(RELUME_WITH_PCL "Build PCD export (relume export) and the depth outlier filter" ${RELUME_PCL_FOUND})
message(STATUS "relume: V4L2 node ${RELUME_WITH_V4L2}, libcamera node ${RELUME_WITH_LIBCAMERA}, "
               "viewer node ${RELUME_WITH_VIEWER}, ROS bag nodes ${RELUME_WITH_ROSBAG}, "
               "DDS nodes ${RELUME_WITH_DDS}, mesh fusion (Open3D) ${RELUME_WITH_OPEN3D}, "
               "PCL ${RELUME_WITH_PCL}")

# ---- The layers: one library each, lowest first. Each links only the layers below it that
# cmake/check_layers.cmake allows, and its third-party libraries PRIVATE wherever its headers do
# not expose them; that script, run before anything compiles, rejects an #include that crosses
# the layers the wrong way. ----
file(GLOB_RECURSE RELUME_LAYERED_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_SOURCE_DIR}/lib/*.h ${CMAKE_SOURCE_DIR}/lib/*.cpp ${CMAKE_SOURCE_DIR}/msgs/*.h
  ${CMAKE_SOURCE_DIR}/msgs/*.cpp ${CMAKE_SOURCE_DIR}/nodes/*.h ${CMAKE_SOURCE_DIR}/nodes/*.cpp
  ${CMAKE_SOURCE_DIR}/apps/*.h ${CMAKE_SOURCE_DIR}/apps/*.cpp)
add_custom_command(
  OUTPUT ${CMAKE_BINARY_DIR}/layers.checked
  COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_SOURCE_DIR} -P ${CMAKE_SOURCE_DIR}/cmake/check_layers.cmake
  COMMAND ${CMAKE_COMMAND} -E touch ${CMAKE_BINARY_DIR}/layers.checked
  DEPENDS ${RELUME_LAYERED_SOURCES} ${CMAKE_SOURCE_DIR}/cmake/check_layers.cmake
  COMMENT "Checking that no #include crosses the layers the wrong way")
add_custom_target(relume_layer_check DEPENDS ${CMAKE_BINARY_DIR}/layers.checked)

function(relume_layer name)
  add_library(${name} STATIC ${ARGN})
  target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR})
  add_dependencies(${name} relume_layer_check)
endfunction()

# lib/core: plain types, the calibration, the radiance-field interface.
relume_layer(relume_core lib/core/camera_response.cpp lib/core/material.cpp)
target_link_libraries(relume_core PUBLIC Eigen3::Eigen)

# msgs/: the message types.
relume_layer(relume_msgs msgs/image_msg.cpp msgs/pose_stamped.cpp)
target_link_libraries(relume_msgs PUBLIC relume_core opencv_core nlohmann_json::nlohmann_json)

# lib/graph: the runtime (queues, nodes, launch files, executor); it knows no message type.
relume_layer(relume_graph
  lib/graph/duration_stats.cpp
  lib/graph/executor.cpp
  lib/graph/graph.cpp
  lib/graph/launch_file.cpp
  lib/graph/message_queue.cpp
  lib/graph/node.cpp
  lib/graph/node_registry.cpp
  lib/graph/param.cpp
  lib/graph/port.cpp
  lib/graph/process_setup.cpp)
target_link_libraries(relume_graph PUBLIC relume_core yaml-cpp nlohmann_json::nlohmann_json
                      Threads::Threads)

# lib/io: calibration, colour, datasets, images, capture.
relume_layer(relume_io
  lib/io/calibration_io.cpp
  lib/io/color_linearizer.cpp
  lib/io/durable_file.cpp
  lib/io/image_file.cpp
  lib/io/pixel_formats.cpp
  lib/io/rgbd_dataset.cpp
  lib/io/ros_image.cpp
  lib/io/shm_zombies.cpp
  lib/io/test_pattern.cpp
  lib/io/tum_writer.cpp)
target_link_libraries(relume_io PUBLIC relume_core opencv_core opencv_imgproc opencv_imgcodecs
                      PRIVATE yaml-cpp)

# lib/geometry: meshes, Embree, ray-casting, tracking.
relume_layer(relume_geometry
  lib/geometry/depth_outlier_filter.cpp
  lib/geometry/depth_registration.cpp
  lib/geometry/embree_scene.cpp
  lib/geometry/frame_sampler.cpp
  lib/geometry/frame_tracker.cpp
  lib/geometry/mesh_icp.cpp
  lib/geometry/mesh_io.cpp
  lib/geometry/motion.cpp
  lib/geometry/motion_blur.cpp
  lib/geometry/pixel_rays.cpp
  lib/geometry/ply_header.cpp
  lib/geometry/primitive_meshes.cpp
  lib/geometry/relocalizer.cpp
  lib/geometry/rig_offset_fit.cpp
  lib/geometry/surface_sampler.cpp
  lib/geometry/trajectory_metrics.cpp)
target_link_libraries(relume_geometry PUBLIC relume_io
                      PRIVATE embree assimp::assimp TBB::tbb opencv_calib3d Ceres::ceres)

# lib/illum: the local linear models and the voxel baseline.
relume_layer(relume_illum
  lib/illum/emitter_fit.cpp
  lib/illum/confidence.cpp
  lib/illum/feedback_image.cpp
  lib/illum/illumination_field.cpp
  lib/illum/frame_gain.cpp
  lib/illum/illumination_learner.cpp
  lib/illum/local_model.cpp
  lib/illum/model_file.cpp
  lib/illum/model_grid.cpp
  lib/illum/model_pruning.cpp
  lib/illum/model_replay.cpp
  lib/illum/model_store.cpp
  lib/illum/pixel_query.cpp
  lib/illum/reach_key.cpp
  lib/illum/rls.cpp
  lib/illum/voxel_volume.cpp)
target_link_libraries(relume_illum PUBLIC relume_geometry PRIVATE TBB::tbb Ceres::ceres)
# The lockstep replay and the eight-wide neighbour test must agree to the bit with their
# one-at-a-time definitions: no fused multiply-adds (on a target with FMA, GCC would fuse some
# and not others). Their lane vectors are wider than SSE2 registers, which only changes how they
# would be passed, never done here.
set_source_files_properties(lib/illum/model_replay.cpp lib/illum/reach_key.cpp PROPERTIES
  COMPILE_OPTIONS "-ffp-contract=off;-Wno-psabi")
# The feedback's tile kernel passes eight-float vectors between functions built for different
# targets: only how they would be passed changes, never done across a library boundary.
set_source_files_properties(lib/illum/pixel_query.cpp PROPERTIES COMPILE_OPTIONS "-Wno-psabi")

# lib/render: virtual objects, the differential path tracer, HDR fit, denoiser, the sim camera.
relume_layer(relume_render
  lib/render/ar_renderer.cpp
  lib/render/ar_scene.cpp
  lib/render/bsdf.cpp
  lib/render/compositor.cpp
  lib/render/denoiser.cpp
  lib/render/differential_renderer.cpp
  lib/render/distant_radiance.cpp
  lib/render/emitter_sampler.cpp
  lib/render/hdr_fit.cpp
  lib/render/camera_effects.cpp
  lib/render/sim_path_tracer.cpp
  lib/render/sim_scene.cpp
  lib/render/sim_trajectory.cpp
  lib/render/virtual_scene.cpp)
target_link_libraries(relume_render PUBLIC relume_illum relume_geometry
                      PRIVATE Ceres::ceres embree TBB::tbb yaml-cpp nlohmann_json::nlohmann_json
                      opencv_calib3d)
# The a-trous kernel's lane vectors are wider than SSE2 registers, which only changes how they
# would be passed between functions, never done here (everything is inlined into each kernel).
set_source_files_properties(lib/render/denoiser.cpp PROPERTIES COMPILE_OPTIONS "-Wno-psabi")

# lib/eval: scoring against held-out views, and the report.
relume_layer(relume_eval lib/eval/eval_views.cpp lib/eval/reference_noise.cpp lib/eval/report.cpp
             lib/eval/scoring.cpp lib/eval/true_emitters.cpp lib/eval/view_gain.cpp)
target_link_libraries(relume_eval PUBLIC relume_render nlohmann_json::nlohmann_json
                      PRIVATE TBB::tbb)

# Optional back-ends of lib/io.
if(RELUME_WITH_V4L2)
  target_sources(relume_io PRIVATE lib/io/v4l2_capture.cpp lib/io/v4l2_device.cpp)
endif()
if(RELUME_WITH_LIBCAMERA)
  target_sources(relume_io PRIVATE lib/io/libcamera_capture.cpp)
  target_link_libraries(relume_io PRIVATE PkgConfig::LIBCAMERA)
endif()
if(RELUME_WITH_ROSBAG)
  # ROS 1's generated messages use std::allocator<void>::rebind, which C++20 removed: the one
  # file that includes them is C++17. lib/io/rosbag_log.h exposes no ROS type.
  add_library(relume_io_rosbag OBJECT lib/io/rosbag_log.cpp)
  set_target_properties(relume_io_rosbag PROPERTIES CXX_STANDARD 17)
  target_include_directories(relume_io_rosbag PRIVATE ${CMAKE_SOURCE_DIR})
  target_include_directories(relume_io_rosbag SYSTEM PRIVATE ${RELUME_ROSBAG_INCLUDE_DIRS})
  target_link_libraries(relume_io_rosbag PRIVATE relume_core opencv_core)
  add_dependencies(relume_io_rosbag relume_layer_check)
  target_sources(relume_io PRIVATE $<TARGET_OBJECTS:relume_io_rosbag>)
  target_link_libraries(relume_io PRIVATE ${RELUME_ROSBAG_LIBRARIES})
endif()
if(RELUME_WITH_DDS)
  # The ROS 2 types, generated from msgs/ros2/<package>/msg/<Type>.idl into the build tree with
  # the same folders (their headers include each other as "<package>/msg/<Type>.h"). fastddsgen
  # also writes the types an IDL includes beside it; only each IDL's own are compiled.
  set(RELUME_ROS2_IDL builtin_interfaces/msg/Time std_msgs/msg/Header sensor_msgs/msg/Image
      sensor_msgs/msg/RegionOfInterest sensor_msgs/msg/CameraInfo geometry_msgs/msg/Point
      geometry_msgs/msg/Quaternion geometry_msgs/msg/Pose geometry_msgs/msg/PoseStamped
      relume_msgs/msg/FrameExposure)
  set(RELUME_ROS2_GEN ${CMAKE_BINARY_DIR}/ros2_types)
  set(RELUME_ROS2_SOURCES "")
  foreach(idl ${RELUME_ROS2_IDL})
    get_filename_component(dir ${idl} DIRECTORY)
    get_filename_component(name ${idl} NAME)
    set(out ${RELUME_ROS2_GEN}/${dir})
    add_custom_command(
      OUTPUT ${out}/${name}.cxx ${out}/${name}.h ${out}/${name}PubSubTypes.cxx
             ${out}/${name}PubSubTypes.h
      COMMAND ${CMAKE_COMMAND} -E make_directory ${out}
      COMMAND ${RELUME_FASTDDSGEN} -replace -I ${CMAKE_SOURCE_DIR}/msgs/ros2 -d ${out}
              ${CMAKE_SOURCE_DIR}/msgs/ros2/${idl}.idl > ${out}/${name}.fastddsgen.log
      DEPENDS ${CMAKE_SOURCE_DIR}/msgs/ros2/${idl}.idl
      COMMENT "fastddsgen ${idl}.idl")
    list(APPEND RELUME_ROS2_SOURCES ${out}/${name}.cxx ${out}/${name}PubSubTypes.cxx)
  endforeach()
  add_library(relume_ros2_types STATIC ${RELUME_ROS2_SOURCES})
  target_include_directories(relume_ros2_types SYSTEM PUBLIC ${RELUME_ROS2_GEN})
  target_link_libraries(relume_ros2_types PUBLIC fastrtps fastcdr)
  set_target_properties(relume_ros2_types PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_compile_options(relume_ros2_types PRIVATE -w)  # generated code
  target_sources(relume_io PRIVATE lib/io/dds_bridge.cpp)
  target_link_libraries(relume_io PRIVATE relume_ros2_types)
endif()
if(RELUME_WITH_OPEN3D)
  # Open3D's headers bring their own Eigen and fmt settings: kept to the one file that uses them.
  target_sources(relume_geometry PRIVATE lib/geometry/mesh_distance.cpp lib/geometry/mesh_simplify.cpp
                 lib/geometry/tsdf_fusion.cpp)
  target_link_libraries(relume_geometry PRIVATE Open3D::Open3D)
  target_compile_definitions(relume_geometry PUBLIC RELUME_HAVE_OPEN3D)
endif()
if(RELUME_WITH_PCL)
  target_sources(relume_io PRIVATE lib/io/pcd_file.cpp)
  target_include_directories(relume_io SYSTEM PRIVATE ${RELUME_PCL_INCLUDE_DIR}
                             ${RELUME_FLANN_INCLUDE_DIR})
  target_link_libraries(relume_io PRIVATE ${RELUME_PCL_LIBRARIES})
  target_compile_definitions(relume_io PUBLIC RELUME_HAVE_PCL)
  target_include_directories(relume_geometry SYSTEM PRIVATE ${RELUME_PCL_INCLUDE_DIR}
                             ${RELUME_FLANN_INCLUDE_DIR})
  target_link_libraries(relume_geometry PRIVATE ${RELUME_PCL_LIBRARIES})
endif()
if(RELUME_WITH_VIEWER)
  target_sources(relume_io PRIVATE lib/io/display.cpp)
  target_link_libraries(relume_io PRIVATE X11::X11)
endif()

# Everything in lib/ and msgs/, for the nodes, tests and benchmarks.
add_library(relume_lib INTERFACE)
target_link_libraries(relume_lib INTERFACE relume_eval relume_render relume_illum relume_geometry
                      relume_io relume_graph relume_msgs relume_core)

# ---- nodes/: one folder per node; an object library keeps their registrations ----
set(RELUME_NODE_SOURCES
  nodes/ar_renderer/ar_renderer.cpp
  nodes/ar_scorer/ar_scorer.cpp
  nodes/dataset_replay/dataset_replay.cpp
  nodes/emitter_fitter/emitter_fitter.cpp
  nodes/emitter_oracle/emitter_oracle.cpp
  nodes/estimate_scorer/estimate_scorer.cpp
  nodes/eval_report/eval_report.cpp
  nodes/eval_views/eval_views.cpp
  nodes/illumination_learner/illumination_learner.cpp
  nodes/image_writer/image_writer.cpp
  nodes/pose_tracker/pose_tracker.cpp
  nodes/raycaster/raycaster.cpp
  nodes/recorder/recorder.cpp
  nodes/sim_camera/sim_camera.cpp
  nodes/test_pattern_camera/test_pattern_camera.cpp
  nodes/trajectory_writer/trajectory_writer.cpp
  nodes/virtual_scene_loader/virtual_scene_loader.cpp
  nodes/voxel_learner/voxel_learner.cpp
)
if(RELUME_WITH_V4L2)
  list(APPEND RELUME_NODE_SOURCES nodes/v4l2_camera/v4l2_camera.cpp)
endif()
if(RELUME_WITH_LIBCAMERA)
  list(APPEND RELUME_NODE_SOURCES nodes/libcamera_camera/libcamera_camera.cpp)
endif()
if(RELUME_WITH_ROSBAG)
  list(APPEND RELUME_NODE_SOURCES nodes/rosbag_replay/rosbag_replay.cpp
       nodes/rosbag_recorder/rosbag_recorder.cpp)
endif()
if(RELUME_WITH_DDS)
  list(APPEND RELUME_NODE_SOURCES nodes/dds_publisher/dds_publisher.cpp
       nodes/dds_subscriber/dds_subscriber.cpp)
endif()
if(RELUME_WITH_OPEN3D)
  list(APPEND RELUME_NODE_SOURCES nodes/mesh_fusion/mesh_fusion.cpp)
endif()
if(RELUME_WITH_VIEWER)
  list(APPEND RELUME_NODE_SOURCES nodes/viewer/viewer.cpp)
endif()
add_library(relume_nodes OBJECT ${RELUME_NODE_SOURCES})
target_link_libraries(relume_nodes PUBLIC relume_lib opencv_highgui)
add_dependencies(relume_nodes relume_layer_check)

# ---- apps/relume: the CLI ----
add_library(relume_cli STATIC apps/relume/cli.cpp apps/relume/calibrate_rig.cpp
            apps/relume/evaluate.cpp apps/relume/simulate.cpp apps/relume/evaluate_graph.cpp
            apps/relume/run_launch.cpp)
target_link_libraries(relume_cli PUBLIC relume_lib CLI11::CLI11 PRIVATE TBB::tbb)
if(RELUME_WITH_OPEN3D)
  # `relume fuse` runs launch/fuse.yaml itself, built in, so that it needs no install path.
  file(READ ${CMAKE_SOURCE_DIR}/launch/fuse.yaml RELUME_FUSE_YAML)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/launch/fuse.yaml)
  file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/generated/fuse_launch.cpp
       CONTENT "#include \"apps/relume/fuse.h\"\nnamespace relume::cli {\nconst char* const kFuseLaunchYaml = R\"relume_yaml(@RELUME_FUSE_YAML@)relume_yaml\";\n}\n"
       @ONLY)
  target_sources(relume_cli PRIVATE apps/relume/fuse.cpp ${CMAKE_BINARY_DIR}/generated/fuse_launch.cpp)
endif()
if(RELUME_WITH_PCL)
  target_sources(relume_cli PRIVATE apps/relume/export.cpp)
endif()
add_executable(relume apps/relume/main.cpp)
target_link_libraries(relume PRIVATE relume_cli relume_nodes)

# ---- tests/, bench/ and fuzz/ ----
enable_testing()
if(RELUME_BUILD_TESTS)
  include(GoogleTest)
  add_subdirectory(tests)
  add_subdirectory(bench)
endif()
add_subdirectory(fuzz)
