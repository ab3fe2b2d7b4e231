# The PreGME core in a project of your own: install it once (from the repository root,
#   cmake -S . -B build/core -DPREGME_BUILD_PYTHON=OFF && cmake --install build/core --prefix <prefix>
# ), then build this folder with -DCMAKE_PREFIX_PATH=<prefix> (and Eigen 3.4 where CMake finds it).
# Or, without installing: add_subdirectory(<pregme checkout>) and link the same target.
cmake_minimum_required(VERSION 3.18)
project(pregme_example LANGUAGES CXX)

find_package(pregme 0.1 REQUIRED)

add_executable(pregme_loop pregme_loop.cpp)
target_link_libraries(pregme_loop PRIVATE pregme::core)
