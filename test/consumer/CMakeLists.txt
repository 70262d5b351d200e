# SPDX-License-Identifier: GPL-3.0-or-later
# A project that uses the installed package, as another code would.
cmake_minimum_required(VERSION 3.16)
project(vmo_consumer LANGUAGES CXX)
find_package(VariationalMeshOptimization 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE VMO::VariationalMeshOptimization)
