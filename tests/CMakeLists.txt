# Nodes that exist only to exercise the runtime: sources, relays and sinks that record what they see.
add_library(relume_test_nodes OBJECT graph/test_nodes.cpp)
target_link_libraries(relume_test_nodes PUBLIC relume_graph relume_msgs)

# Per test, seconds; scripts/sanitize.sh raises it for the instrumented builds.
set(RELUME_TEST_TIMEOUT 120 CACHE STRING "ctest timeout per test, seconds")

function(relume_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE relume_lib relume_test_nodes GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    RELUME_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    RELUME_SHARED_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT ${RELUME_TEST_TIMEOUT})
endfunction()

relume_test(graph_tests
  graph/message_queue_test.cpp
  graph/launch_file_test.cpp
  graph/executor_test.cpp
  graph/duration_stats_test.cpp
  graph/message_pool_test.cpp)
# The runtime's tests need the runtime only, so that a ThreadSanitizer build of them
# (scripts/sanitize.sh tsan) compiles no more than it checks.
set_property(TARGET graph_tests PROPERTY LINK_LIBRARIES
             relume_graph relume_msgs relume_test_nodes GTest::gtest GTest::gtest_main)

relume_test(cli_tests cli_test.cpp node_headers_test.cpp fault_test.cpp)
target_link_libraries(cli_tests PRIVATE relume_cli relume_nodes)
# The fault tests run the shipped binary in a process of its own (a mount namespace, a signal).
target_compile_definitions(cli_tests PRIVATE RELUME_BINARY="$<TARGET_FILE:relume>")
add_dependencies(cli_tests relume)

relume_test(io_tests io/calibration_test.cpp io/dataset_test.cpp io/v4l2_test.cpp
            io/ros_image_test.cpp io/stamp_pairer_test.cpp io/shm_zombies_test.cpp)
if(RELUME_WITH_V4L2)
  target_compile_definitions(io_tests PRIVATE RELUME_WITH_V4L2=1)
endif()
if(RELUME_WITH_LIBCAMERA)
  target_compile_definitions(io_tests PRIVATE RELUME_WITH_LIBCAMERA=1)
endif()
target_link_libraries(io_tests PRIVATE relume_nodes)

if(RELUME_WITH_ROSBAG)
  relume_test(rosbag_tests io/rosbag_test.cpp)
  target_link_libraries(rosbag_tests PRIVATE relume_cli relume_nodes)
endif()

if(RELUME_WITH_DDS)
  relume_test(dds_tests io/dds_test.cpp)
  target_compile_definitions(dds_tests PRIVATE RELUME_BINARY="$<TARGET_FILE:relume>")
  add_dependencies(dds_tests relume)
endif()

if(RELUME_WITH_VIEWER)
  relume_test(viewer_tests io/viewer_test.cpp)
  target_link_libraries(viewer_tests PRIVATE relume_nodes X11::X11)
endif()

add_library(relume_test_scenes_t OBJECT geometry/scenes.cpp)
target_link_libraries(relume_test_scenes_t PUBLIC relume_lib)
relume_test(geometry_tests geometry/geometry_test.cpp geometry/tracking_test.cpp
            geometry/depth_registration_test.cpp geometry/rig_offset_fit_test.cpp
            geometry/motion_blur_test.cpp)
target_link_libraries(geometry_tests PRIVATE relume_test_scenes_t relume_nodes)
if(RELUME_WITH_OPEN3D)
  target_sources(geometry_tests PRIVATE geometry/fusion_test.cpp)
endif()
if(RELUME_WITH_OPEN3D)
  relume_test(fusion_tests fusion_cli_test.cpp)
  target_link_libraries(fusion_tests PRIVATE relume_cli relume_nodes relume_test_scenes_t)
endif()
if(RELUME_WITH_PCL)
  relume_test(pcd_tests io/pcd_test.cpp)
  target_link_libraries(pcd_tests PRIVATE relume_cli ${RELUME_PCL_LIBRARIES})
  target_include_directories(pcd_tests SYSTEM PRIVATE ${RELUME_PCL_INCLUDE_DIR}
                             ${RELUME_FLANN_INCLUDE_DIR})
endif()

relume_test(illum_tests illum/rls_test.cpp illum/learner_test.cpp illum/frame_gain_test.cpp illum/replay_test.cpp
            illum/reach_key_test.cpp illum/model_grid_test.cpp illum/model_file_test.cpp
            illum/confidence_test.cpp illum/pruning_test.cpp illum/planar_regions_test.cpp
            illum/weight_exp_test.cpp illum/pixel_query_test.cpp illum/feedback_image_test.cpp)
target_link_libraries(illum_tests PRIVATE relume_nodes relume_test_scenes_t)

relume_test(eval_tests eval/reference_noise_test.cpp eval/view_gain_test.cpp)

relume_test(render_tests render/render_test.cpp render/sim_test.cpp render/emitter_test.cpp
            render/camera_effects_test.cpp
            render/sim_emitters_test.cpp)
target_link_libraries(render_tests PRIVATE relume_nodes relume_test_scenes_t)

# The layering check (cmake/check_layers.cmake) on small trees: each crossing is refused with the
# file and the include it names, and a tree of allowed includes passes.
function(relume_layer_test name tree expected)
  add_test(NAME LayerCheck.${name}
           COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/layers/${tree}
                   -P ${CMAKE_SOURCE_DIR}/cmake/check_layers.cmake)
  set_tests_properties(LayerCheck.${name} PROPERTIES PASS_REGULAR_EXPRESSION "${expected}")
endfunction()
relume_layer_test(RefusesAMessageIncludingAnAlgorithm msgs_up
                  "msgs/bad.h includes lib/geometry/embree_scene.h \\(layer msgs may not include geometry\\)")
relume_layer_test(RefusesALayerIncludingOneAboveIt lib_up
                  "lib/illum/bad.h includes lib/render/ar_renderer.h \\(layer illum may not include render\\)")
relume_layer_test(RefusesANodeIncludingAnotherNode node_to_node
                  "nodes/a/a.h includes nodes/b/b.h")
add_test(NAME LayerCheck.AcceptsIncludesDownTheLayers
         COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/layers/allowed
                 -P ${CMAKE_SOURCE_DIR}/cmake/check_layers.cmake)
