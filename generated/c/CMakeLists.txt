# CMakeLists.txt of the PVTOL controller library (copied verbatim by `pvtol-sym codegen`; docs/c-api.md).
#
# In a firmware, ROS or other CMake build, two lines:
#   add_subdirectory(path/to/this/folder pvtol_controller)
#   target_link_libraries(your_target PRIVATE pvtol::controller)
# Options: PVTOL_FLOAT (single precision; propagated to everything that links the target).
# Standalone: cmake -S . -B build && cmake --build build && cmake --install build --prefix PREFIX installs
# the library, the headers (include/pvtol_controller/), a CMake package (find_package(pvtol_controller))
# and a pkg-config file (pkg-config --cflags --libs pvtol_controller).
cmake_minimum_required(VERSION 3.13)
project(pvtol_controller VERSION 1.0.0 LANGUAGES C)

option(PVTOL_FLOAT "Build the library in single precision (pvtol_real is float)" OFF)

add_library(pvtol_controller pvtol_controller.c)
add_library(pvtol::controller ALIAS pvtol_controller)
target_include_directories(pvtol_controller PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:include/pvtol_controller>)
set_target_properties(pvtol_controller PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
  POSITION_INDEPENDENT_CODE ON EXPORT_NAME controller)
if(PVTOL_FLOAT)
  # Public: the header's pvtol_real must match in the library and in its callers.
  target_compile_definitions(pvtol_controller PUBLIC PVTOL_FLOAT)
endif()

# libm where the toolchain has a separate one (glibc, newlib; not MSVC or macOS, where it is in the C library).
find_library(PVTOL_LIBM m)
if(PVTOL_LIBM)
  target_link_libraries(pvtol_controller PUBLIC m)
  set(PVTOL_PC_LIBS_PRIVATE "-lm")
endif()

# Only when this is the top-level project: a firmware build that adds the folder gets no install rules.
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  install(TARGETS pvtol_controller EXPORT pvtol_controller_targets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(FILES pvtol_controller.h pvtol_params_default.h
    DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pvtol_controller)
  install(EXPORT pvtol_controller_targets NAMESPACE pvtol:: FILE pvtol_controllerTargets.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pvtol_controller)
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/pvtol_controllerConfig.cmake
    "include(\${CMAKE_CURRENT_LIST_DIR}/pvtol_controllerTargets.cmake)\n")
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pvtol_controllerConfigVersion.cmake
    COMPATIBILITY SameMajorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pvtol_controllerConfig.cmake
    ${CMAKE_CURRENT_BINARY_DIR}/pvtol_controllerConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pvtol_controller)
  if(PVTOL_FLOAT)
    set(PVTOL_PC_CFLAGS "-DPVTOL_FLOAT")
  endif()
  # Relocatable: the prefix is found from where the .pc file is (so `cmake --install --prefix` works).
  file(RELATIVE_PATH PVTOL_PC_PREFIX "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
  configure_file(pvtol_controller.pc.in ${CMAKE_CURRENT_BINARY_DIR}/pvtol_controller.pc @ONLY)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pvtol_controller.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
endif()
