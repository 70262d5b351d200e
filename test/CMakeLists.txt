# SPDX-License-Identifier: GPL-3.0-or-later
# Few, lean test executables: CGAL code compiles slowly.
add_executable(test_kernel test_kernel.cpp)
target_link_libraries(test_kernel PRIVATE VariationalMeshOptimization vmo_build_flags)
add_test(NAME kernel COMMAND test_kernel)

add_executable(test_mesh_3 test_mesh_3.cpp)
target_link_libraries(test_mesh_3 PRIVATE vmo_tools)
add_test(NAME mesh_3 COMMAND test_mesh_3 ${VMO_DATA_DIR}/meshes/hand.off)

add_executable(test_surface test_surface.cpp)
target_link_libraries(test_surface PRIVATE VariationalMeshOptimization vmo_build_flags)
add_test(NAME surface COMMAND test_surface ${VMO_DATA_DIR})

if(TARGET vmo)
  add_test(NAME command_line COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:vmo>
                                     ${CMAKE_CURRENT_BINARY_DIR}/cli_work ${VMO_DATA_DIR})
  add_test(NAME file_safety COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/file_safety_test.sh $<TARGET_FILE:vmo>
                                    ${CMAKE_CURRENT_BINARY_DIR}/file_safety_work)
  # Mutants of small valid files for every reader, under a memory limit and a timeout.
  add_test(NAME fuzz_readers COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_readers.py $<TARGET_FILE:vmo>
                                     ${CMAKE_CURRENT_BINARY_DIR}/fuzz_work ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_corpus)
endif()

if(VMO_BUILD_EXAMPLES)
  add_test(NAME example_c3t3 COMMAND optimize_c3t3_example)
  add_test(NAME example_arrays COMMAND optimize_arrays_example)
endif()

# Another project finds the installed package with find_package and builds.
add_test(NAME consumer_project
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR}
                      ${CMAKE_CURRENT_BINARY_DIR}/consumer_work)
