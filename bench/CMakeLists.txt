# Benchmarks print figures with a baseline measured in the same run; they are never run by ctest.
add_executable(graph_chain_bench graph_chain_bench.cpp)
target_link_libraries(graph_chain_bench PRIVATE relume_lib)
add_library(relume_test_scenes STATIC ${CMAKE_SOURCE_DIR}/tests/geometry/scenes.cpp)
target_link_libraries(relume_test_scenes PUBLIC relume_lib)
add_executable(raycast_bench raycast_bench.cpp)
target_link_libraries(raycast_bench PRIVATE relume_lib relume_test_scenes)
add_executable(learning_bench learning_bench.cpp)
target_link_libraries(learning_bench PRIVATE relume_lib)
