cmake_minimum_required(VERSION 3.18)  # FindOpenVDB.cmake needs 3.18
project(rangequad VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(RANGEQUAD_BUILD_TESTS "Build the GoogleTest suite" ON)
option(RANGEQUAD_BUILD_BENCHMARKS "Build the benchmark tools" ON)
# Hardening builds (README "Hardening"), each in a build folder of its own: RQ_SANITIZE instruments the
# library and everything linked to it with AddressSanitizer + UndefinedBehaviorSanitizer (scripts/test.sh
# --sanitize); RQ_FUZZ (clang only) adds libFuzzer's coverage instrumentation and builds the targets of fuzz/
# (scripts/fuzz.sh). Findings abort instead of printing and going on, so a test or a fuzz run fails on them.
option(RQ_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RQ_FUZZ "Build the libFuzzer targets of fuzz/ (clang; implies RQ_SANITIZE)" OFF)
add_library(rangequad_instrumentation INTERFACE)
if(RQ_FUZZ OR RQ_SANITIZE)
  target_compile_options(rangequad_instrumentation INTERFACE
    -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(rangequad_instrumentation INTERFACE -fsanitize=address,undefined)
endif()
if(RQ_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "RQ_FUZZ needs clang (libFuzzer), e.g. -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  target_compile_options(rangequad_instrumentation INTERFACE -fsanitize=fuzzer-no-link)
endif()
if(RQ_FUZZ OR RQ_SANITIZE)
  # OpenVDB's reader has UB of its own on malformed files (fuzz/ubsan_ignorelist.txt), which the tests and the
  # fuzzers feed it; vdb_source.cpp is the only file that reads with it. GCC has no ignore list: it skips
  # those checks there instead.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    set(RQ_OPENVDB_UBSAN -fsanitize-ignorelist=${PROJECT_SOURCE_DIR}/fuzz/ubsan_ignorelist.txt)
  else()
    set(RQ_OPENVDB_UBSAN -fno-sanitize=bool,alignment)
  endif()
  set_source_files_properties(${PROJECT_SOURCE_DIR}/src/scene/vdb_source.cpp PROPERTIES
    COMPILE_OPTIONS "${RQ_OPENVDB_UBSAN}")
endif()

# Debian ships only a find module for OpenVDB; its folder also holds stale FindTBB/FindOpenEXR
# modules, so config packages must win (see ../shared/BUILD-NOTES.md).
set(CMAKE_FIND_PACKAGE_PREFER_CONFIG ON)
list(APPEND CMAKE_MODULE_PATH /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB)
find_package(TBB 2021 REQUIRED COMPONENTS tbb)
find_package(Imath 3 REQUIRED)
find_package(OpenEXR 3 REQUIRED)
find_package(OpenVDB 10 REQUIRED COMPONENTS openvdb)
find_package(embree 3 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Freetype REQUIRED)  # OpenSCAD's text()
find_package(Threads REQUIRED)
# CHOLMOD (optional): the cross-field's sparse Cholesky. SuiteSparse 5.12 ships no CMake config and no .pc
# file (see ../shared/BUILD-NOTES.md); without it the field falls back to Eigen's SimplicialLDLT.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
find_library(CHOLMOD_LIBRARY cholmod)
find_library(SUITESPARSE_CONFIG_LIBRARY suitesparseconfig)
if(CHOLMOD_INCLUDE_DIR AND CHOLMOD_LIBRARY AND SUITESPARSE_CONFIG_LIBRARY)
  add_library(SuiteSparse::CHOLMOD UNKNOWN IMPORTED)
  set_target_properties(SuiteSparse::CHOLMOD PROPERTIES IMPORTED_LOCATION "${CHOLMOD_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${CHOLMOD_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "${SUITESPARSE_CONFIG_LIBRARY}")
  set(RANGEQUAD_HAVE_CHOLMOD ON)
  message(STATUS "rangequad: CHOLMOD found (${CHOLMOD_LIBRARY})")
else()
  set(RANGEQUAD_HAVE_CHOLMOD OFF)
  message(STATUS "rangequad: CHOLMOD not found; the cross-field uses Eigen's SimplicialLDLT")
endif()

# The library: one folder per pipeline stage under src/, public headers under include/rangequad/.
file(GLOB_RECURSE RANGEQUAD_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.cpp)
add_library(rangequad_lib STATIC ${RANGEQUAD_SOURCES})
set_target_properties(rangequad_lib PROPERTIES OUTPUT_NAME rangequad POSITION_INDEPENDENT_CODE ON)
target_include_directories(rangequad_lib PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(rangequad_lib
  PUBLIC Eigen3::Eigen TBB::tbb rangequad_instrumentation
  PRIVATE OpenVDB::openvdb embree OpenEXR::OpenEXR Imath::Imath nlohmann_json::nlohmann_json
          ZLIB::ZLIB Freetype::Freetype Threads::Threads)
if(RANGEQUAD_HAVE_CHOLMOD)
  # Private: only the .cpp files of the sparse factorizations (field, param) include it.
  target_link_libraries(rangequad_lib PRIVATE SuiteSparse::CHOLMOD)
  target_compile_definitions(rangequad_lib PRIVATE RANGEQUAD_HAVE_CHOLMOD=1)
endif()
target_compile_options(rangequad_lib PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)

add_executable(rangequad tools/rangequad.cpp)
target_link_libraries(rangequad PRIVATE rangequad_lib CLI11::CLI11 nlohmann_json::nlohmann_json)
# Regenerates the derived files of scenes/ (the level set and the triangle soup; scripts/make_scene_data.sh).
add_executable(rangequad_make_scene_data tools/make_scene_data.cpp)
target_link_libraries(rangequad_make_scene_data PRIVATE rangequad_lib)

if(RANGEQUAD_BUILD_BENCHMARKS)
  add_executable(rangequad_bench tools/bench_acquire.cpp)
  target_link_libraries(rangequad_bench PRIVATE rangequad_lib)
  add_executable(rangequad_bench_winding tools/bench_winding.cpp)
  target_link_libraries(rangequad_bench_winding PRIVATE rangequad_lib)
  add_executable(rangequad_bench_translations tools/bench_translation_reduction.cpp)
  target_link_libraries(rangequad_bench_translations PRIVATE rangequad_lib)
  add_executable(rangequad_bench_atlas tools/bench_atlas_field.cpp)
  target_link_libraries(rangequad_bench_atlas PRIVATE rangequad_lib)
  add_executable(rangequad_bench_voxel_quads tools/bench_voxel_quads.cpp)
  target_link_libraries(rangequad_bench_voxel_quads PRIVATE rangequad_lib)
  add_executable(rangequad_diag_singularities tools/diag_singularities.cpp)
  target_link_libraries(rangequad_diag_singularities PRIVATE rangequad_lib)
  # Reads the quad extraction's internals (src/quad/quad_internal.h) to say why its mesh has holes.
  add_executable(rangequad_diag_extraction_holes tools/diag_extraction_holes.cpp)
  target_include_directories(rangequad_diag_extraction_holes PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(rangequad_diag_extraction_holes PRIVATE rangequad_lib)
endif()

if(RANGEQUAD_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB RANGEQUAD_TEST_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/*.cpp)
  add_executable(rangequad_tests ${RANGEQUAD_TEST_SOURCES})
  # zlib: the PNG tests inflate the written images to check their pixels.
  target_link_libraries(rangequad_tests PRIVATE rangequad_lib GTest::gtest GTest::gtest_main
                        nlohmann_json::nlohmann_json ZLIB::ZLIB)
  # The real models made elsewhere (MANIFEST.md there), beside the checkout as CI lays them out.
  set(RQ_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/scenes-data" CACHE PATH
      "Folder of the shared test models (the tests on real models read them)")
  if(NOT IS_DIRECTORY "${RQ_SHARED_DATA_DIR}")
    message(WARNING "No shared test models at ${RQ_SHARED_DATA_DIR}: the tests on real models will fail "
                    "naming the missing files (set -DRQ_SHARED_DATA_DIR=...)")
  endif()
  # Tests never depend on the working directory: data paths are fixed here.
  target_compile_definitions(rangequad_tests PRIVATE
    RQ_SCENES_DIR="${PROJECT_SOURCE_DIR}/scenes"
    RQ_SHARED_DATA_DIR="${RQ_SHARED_DATA_DIR}"
    RQ_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
    RQ_CLI_PATH="$<TARGET_FILE:rangequad>")
  add_dependencies(rangequad_tests rangequad)
  gtest_discover_tests(rangequad_tests DISCOVERY_TIMEOUT 60)
endif()

if(RQ_FUZZ)
  # One libFuzzer binary per parser (fuzz/fuzz_<target>.cpp); the mesh targets reach the in-memory readers
  # of src/io.
  file(GLOB RANGEQUAD_FUZZ_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/fuzz/fuzz_*.cpp)
  foreach(source ${RANGEQUAD_FUZZ_SOURCES})
    get_filename_component(target ${source} NAME_WE)
    add_executable(${target} ${source})
    target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/fuzz)
    target_link_libraries(${target} PRIVATE rangequad_lib)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()
