# SPDX-License-Identifier: GPL-3.0-or-later
add_executable(benchmark_tetrahedral benchmark_tetrahedral.cpp)
target_link_libraries(benchmark_tetrahedral PRIVATE vmo_tools)
add_executable(benchmark_table1 benchmark_table1.cpp)
target_link_libraries(benchmark_table1 PRIVATE vmo_tools)
add_executable(benchmark_surface benchmark_surface.cpp)
target_link_libraries(benchmark_surface PRIVATE vmo_tools)
