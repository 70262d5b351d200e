# SPDX-License-Identifier: GPL-3.0-or-later
cmake_minimum_required(VERSION 3.16)
project(VariationalMeshOptimization VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(VMO_BUILD_TOOLS "Build the vmo program" ON)
option(VMO_BUILD_TESTS "Build the tests" ON)
option(VMO_BUILD_EXAMPLES "Build the examples" ON)
option(VMO_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(VMO_NATIVE_ARCH "Compile this project's programs for this machine's processor" ON)

find_package(CGAL REQUIRED)
message(STATUS "CGAL ${CGAL_VERSION} from ${CGAL_DIR}")
find_package(TBB QUIET)
include(CGAL_TBB_support OPTIONAL)

# ---------------------------------------------------------------- the library
add_library(VariationalMeshOptimization INTERFACE)
add_library(VMO::VariationalMeshOptimization ALIAS VariationalMeshOptimization)
target_include_directories(VariationalMeshOptimization INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_compile_features(VariationalMeshOptimization INTERFACE cxx_std_17)
target_link_libraries(VariationalMeshOptimization INTERFACE CGAL::CGAL)
if(TARGET CGAL::TBB_support)
  target_link_libraries(VariationalMeshOptimization INTERFACE CGAL::TBB_support)
  set(VMO_WITH_TBB ON)
else()
  message(STATUS "TBB not found: the optimizer runs serially")
  set(VMO_WITH_TBB OFF)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/VariationalMeshOptimization)
install(TARGETS VariationalMeshOptimization EXPORT VariationalMeshOptimizationTargets)
set(VMO_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/VariationalMeshOptimization)
install(EXPORT VariationalMeshOptimizationTargets NAMESPACE VMO:: DESTINATION ${VMO_CMAKE_DIR})
configure_package_config_file(cmake/VariationalMeshOptimizationConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/VariationalMeshOptimizationConfig.cmake INSTALL_DESTINATION ${VMO_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/VariationalMeshOptimizationConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/VariationalMeshOptimizationConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/VariationalMeshOptimizationConfigVersion.cmake DESTINATION ${VMO_CMAKE_DIR})

# ---------------------------------------------------------------- sample data
# CGAL's sample surfaces from Debian's libcgal-demo archive (never committed).
set(VMO_DATA_DIR ${CMAKE_CURRENT_BINARY_DIR}/data)
set(VMO_DATA_ARCHIVE /usr/share/doc/libcgal-dev/data.tar.gz)
if(EXISTS ${VMO_DATA_ARCHIVE} AND NOT EXISTS ${VMO_DATA_DIR}/meshes/pinion_small.off)
  execute_process(COMMAND tar -xzf ${VMO_DATA_ARCHIVE} -C ${CMAKE_CURRENT_BINARY_DIR}
                          data/meshes/hand.off data/meshes/elephant.off data/meshes/fandisk.off
                          data/meshes/ChineseDragon-10kv.off data/meshes/pinion_small.off
                  RESULT_VARIABLE VMO_TAR_RESULT)
  if(NOT VMO_TAR_RESULT EQUAL 0)
    message(WARNING "could not unpack CGAL's sample meshes from ${VMO_DATA_ARCHIVE}")
  endif()
endif()

# ---------------------------------------------------------------- build flags
# For this project's own programs (vmo, tests, examples, benchmarks), not for
# the installed library target: the instruction set of the building machine
# makes the kernel about 10% faster here. Fused multiply-adds are left out
# (-mno-fma, and AVX-512, which has them too): they would change the rounding
# of energies, steps and projections, and GCC 12's vectorizer forms them even
# with -ffp-contract=off; without them the results are bit-identical to a
# portable build. Turn the option off for binaries copied to other machines.
add_library(vmo_build_flags INTERFACE)
if(VMO_NATIVE_ARCH)
  include(CheckCXXCompilerFlag)
  set(VMO_NATIVE_FLAGS -march=native -mno-fma -mno-avx512f -ffp-contract=off)
  set(VMO_NATIVE_FLAGS_WORK ON)
  foreach(flag IN LISTS VMO_NATIVE_FLAGS)
    string(MAKE_C_IDENTIFIER "VMO_HAS${flag}" flag_variable)
    check_cxx_compiler_flag(${flag} ${flag_variable})
    if(NOT ${flag_variable})
      set(VMO_NATIVE_FLAGS_WORK OFF)
    endif()
  endforeach()
  if(VMO_NATIVE_FLAGS_WORK)
    target_compile_options(vmo_build_flags INTERFACE ${VMO_NATIVE_FLAGS})
  else()
    message(STATUS "the compiler does not take ${VMO_NATIVE_FLAGS}: portable build")
  endif()
endif()

# ---------------------------------------------------------------- tools
find_path(TETGEN_INCLUDE_DIR tetgen.h)
find_library(TETGEN_LIBRARY tet)
add_library(vmo_tools INTERFACE)
target_include_directories(vmo_tools INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/tools)
target_link_libraries(vmo_tools INTERFACE VariationalMeshOptimization vmo_build_flags)
target_compile_definitions(vmo_tools INTERFACE VMO_DEFAULT_DATA_DIR="${VMO_DATA_DIR}")
if(TETGEN_INCLUDE_DIR AND TETGEN_LIBRARY)
  target_include_directories(vmo_tools INTERFACE ${TETGEN_INCLUDE_DIR})
  target_link_libraries(vmo_tools INTERFACE ${TETGEN_LIBRARY})
  target_compile_definitions(vmo_tools INTERFACE VMO_WITH_TETGEN)
else()
  message(STATUS "TetGen not found: vmo mesh --tetgen is disabled")
endif()

if(VMO_BUILD_TOOLS)
  add_executable(vmo tools/vmo.cpp)
  target_link_libraries(vmo PRIVATE vmo_tools)
  install(TARGETS vmo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

if(VMO_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(VMO_BUILD_BENCHMARKS)
  add_subdirectory(benchmark)
endif()
if(VMO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()
