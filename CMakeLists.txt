cmake_minimum_required(VERSION 3.18...3.31)
project(pregme LANGUAGES CXX)

option(PREGME_BUILD_PYTHON "Build the nanobind extension pregme._core" ON)
option(PREGME_BUILD_TESTS "Build the GoogleTest suite (needs GoogleTest, e.g. Debian's libgtest-dev)" OFF)
option(PREGME_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Python 3.11 REQUIRED COMPONENTS Interpreter)

# Eigen comes from PyPI (cmeel-eigen), which installs a CMake prefix named cmeel.prefix
# into site-packages. Look for it on the interpreter's sys.path (this also covers pip's
# isolated build environment), then fall back to a system Eigen.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import sys, pathlib; print(';'.join(str(p / 'cmeel.prefix') for p in map(pathlib.Path, sys.path) if (p / 'cmeel.prefix').is_dir()))"
  OUTPUT_VARIABLE PREGME_CMEEL_PREFIXES
  OUTPUT_STRIP_TRAILING_WHITESPACE)
list(APPEND CMAKE_PREFIX_PATH ${PREGME_CMEEL_PREFIXES})
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# The controller core is header-only and templated on the scalar (float and double).
add_library(pregme_core INTERFACE)
target_include_directories(pregme_core INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/include)
target_link_libraries(pregme_core INTERFACE Eigen3::Eigen)
target_compile_definitions(pregme_core INTERFACE EIGEN_MPL2_ONLY)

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
