cmake_minimum_required(VERSION 3.18...3.31)
project(pregme VERSION 0.1.0 LANGUAGES CXX)  # the version of pyproject.toml

option(PREGME_BUILD_PYTHON "Build the nanobind extension pregme._core" ON)
option(PREGME_BUILD_TESTS "Build the GoogleTest suite (needs GoogleTest, e.g. Debian's libgtest-dev)" OFF)
option(PREGME_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# `cmake --install` puts the headers and a CMake package (find_package(pregme) -> pregme::core)
# under the prefix. Off inside the Python wheel build (scikit-build-core sets SKBUILD).
option(PREGME_INSTALL_CORE "Install the header-only C++ core and its CMake package" ON)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# Eigen comes from PyPI (cmeel-eigen), which installs a CMake prefix named cmeel.prefix
# into site-packages. Look for it on the interpreter's sys.path (this also covers pip's
# isolated build environment), then fall back to a system Eigen. The core alone needs no Python.
if(PREGME_BUILD_PYTHON)
  find_package(Python 3.11 REQUIRED COMPONENTS Interpreter)
else()
  find_package(Python 3.11 QUIET COMPONENTS Interpreter)
endif()
if(Python_Interpreter_FOUND)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c
      "import sys, pathlib; print(';'.join(str(p / 'cmeel.prefix') for p in map(pathlib.Path, sys.path) if (p / 'cmeel.prefix').is_dir()))"
    OUTPUT_VARIABLE PREGME_CMEEL_PREFIXES
    OUTPUT_STRIP_TRAILING_WHITESPACE)
  list(APPEND CMAKE_PREFIX_PATH ${PREGME_CMEEL_PREFIXES})
endif()
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# The controller core is header-only and templated on the scalar (float and double): link
# pregme::core (here, after add_subdirectory, or after find_package(pregme) from an install).
add_library(pregme_core INTERFACE)
add_library(pregme::core ALIAS pregme_core)
set_target_properties(pregme_core PROPERTIES EXPORT_NAME core)
target_include_directories(pregme_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(pregme_core INTERFACE Eigen3::Eigen)
target_compile_definitions(pregme_core INTERFACE EIGEN_MPL2_ONLY)
target_compile_features(pregme_core INTERFACE cxx_std_17)

if(PREGME_INSTALL_CORE AND NOT SKBUILD)
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  install(DIRECTORY cpp/include/pregme DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(TARGETS pregme_core EXPORT pregmeTargets)
  set(PREGME_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/pregme)
  install(EXPORT pregmeTargets NAMESPACE pregme:: DESTINATION ${PREGME_CMAKE_DIR})
  configure_package_config_file(cmake/pregmeConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/pregmeConfig.cmake
    INSTALL_DESTINATION ${PREGME_CMAKE_DIR})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pregmeConfigVersion.cmake
    COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pregmeConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/pregmeConfigVersion.cmake
    DESTINATION ${PREGME_CMAKE_DIR})
endif()

set(PREGME_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wdouble-promotion)

if(PREGME_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

if(PREGME_BUILD_PYTHON)
  find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
    OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE)
  find_package(nanobind CONFIG REQUIRED)
  # Every cpp/bindings/*.cpp contributes one bind_* function; module.cpp calls them all.
  file(GLOB PREGME_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/bindings/*.cpp)
  nanobind_add_module(_core NB_STATIC ${PREGME_BINDING_SOURCES})
  target_link_libraries(_core PRIVATE pregme_core)
  target_compile_options(_core PRIVATE ${PREGME_WARNINGS})
  install(TARGETS _core LIBRARY DESTINATION pregme)
  # Type stubs (pregme/_core.pyi), generated from the built module by nanobind's stubgen.
  nanobind_add_stub(_core_stub MODULE _core OUTPUT _core.pyi
    PYTHON_PATH $<TARGET_FILE_DIR:_core> DEPENDS _core)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/_core.pyi DESTINATION pregme)

  # pregme._sim: the closed-loop trial in compiled code (cpp/sim/), against MuJoCo's C API from the
  # `mujoco` wheel of the build interpreter (its include/ and libmujoco; no second MuJoCo build).
  # It runs only with that same MuJoCo version (pregme/sim/compiled.py checks); without the wheel
  # it is not built and the Python runner flies every trial.
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c
      "import pathlib, mujoco; p = pathlib.Path(mujoco.__file__).parent; libs = sorted(p.glob('libmujoco.so*')) + sorted(p.glob('libmujoco*.dylib')); print(p / 'include'); print(libs[0] if libs else '')"
    OUTPUT_VARIABLE PREGME_MUJOCO_PATHS OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE PREGME_MUJOCO_RC ERROR_QUIET)
  if(PREGME_MUJOCO_RC EQUAL 0)
    string(REPLACE "\n" ";" PREGME_MUJOCO_PATHS "${PREGME_MUJOCO_PATHS}")
    list(GET PREGME_MUJOCO_PATHS 0 PREGME_MUJOCO_INCLUDE)
    list(LENGTH PREGME_MUJOCO_PATHS PREGME_MUJOCO_N)
    if(PREGME_MUJOCO_N GREATER 1)
      list(GET PREGME_MUJOCO_PATHS 1 PREGME_MUJOCO_LIBRARY)
    endif()
  endif()
  if(PREGME_MUJOCO_LIBRARY AND EXISTS "${PREGME_MUJOCO_INCLUDE}/mujoco/mujoco.h")
    message(STATUS "pregme._sim: MuJoCo from ${PREGME_MUJOCO_LIBRARY}")
    nanobind_add_module(_sim NB_STATIC NOMINSIZE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/sim/module.cpp)
    target_include_directories(_sim PRIVATE ${PREGME_MUJOCO_INCLUDE} ${CMAKE_CURRENT_SOURCE_DIR}/cpp/sim)
    target_link_libraries(_sim PRIVATE pregme_core ${PREGME_MUJOCO_LIBRARY})
    # Same trial, either runner: no fused multiply-adds, so every sum rounds as numpy's does.
    target_compile_options(_sim PRIVATE ${PREGME_WARNINGS} -ffp-contract=off)
    # Installed next to the mujoco package in site-packages (the library is also found by its
    # soname once `import mujoco` has loaded it, which compiled.py does first).
    if(APPLE)
      set_target_properties(_sim PROPERTIES INSTALL_RPATH "@loader_path/../mujoco")
    else()
      set_target_properties(_sim PROPERTIES INSTALL_RPATH "$ORIGIN/../mujoco")
    endif()
    install(TARGETS _sim LIBRARY DESTINATION pregme)
  else()
    message(WARNING "pregme._sim not built: no mujoco wheel for ${Python_EXECUTABLE}; the Python runner flies every trial")
  endif()
endif()

if(PREGME_BUILD_TESTS)
  enable_testing()
  find_package(GTest QUIET)
  if(NOT GTest_FOUND)
    if(EXISTS /usr/src/googletest/CMakeLists.txt)
      add_subdirectory(/usr/src/googletest ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
      add_library(GTest::gtest_main ALIAS gtest_main)
    else()
      message(FATAL_ERROR "GoogleTest not found: install it (Debian: apt-get install libgtest-dev)")
    endif()
  endif()
  include(GoogleTest)
  # One executable per test file, so each component's tests build on their own.
  file(GLOB PREGME_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/tests/*_test.cpp)
  foreach(src ${PREGME_TEST_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE pregme_core GTest::gtest_main)
    target_compile_options(${name} PRIVATE ${PREGME_WARNINGS} -Werror)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  endforeach()
  # Benchmarks are plain executables (no assertions on time), built with the tests.
  file(GLOB PREGME_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/*_bench.cpp)
  foreach(src ${PREGME_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE pregme_core)
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/tests)  # paper_vehicle.hpp
  endforeach()
endif()
