# Benchmarks print figures with a baseline measured in the same run; they are never run by ctest.
add_executable(graph_chain_bench graph_chain_bench.cpp)
target_link_libraries(graph_chain_bench PRIVATE relume_lib)
