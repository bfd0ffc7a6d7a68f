# The C closed-loop example as a CMake project, with the two lines of docs/c-api.md:
#   cmake -S examples/c_closed_loop -B build [-DPVTOL_DIR=path/to/library] [-DPVTOL_FLOAT=ON]
#   cmake --build build && build/closed_loop
cmake_minimum_required(VERSION 3.13)
project(pvtol_closed_loop LANGUAGES C)

set(PVTOL_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../../generated/c" CACHE PATH
    "the library folder written by pvtol-sym codegen")

add_executable(closed_loop closed_loop.c)
add_subdirectory(${PVTOL_DIR} pvtol_controller)
target_link_libraries(closed_loop PRIVATE pvtol::controller)
