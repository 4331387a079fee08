cmake_minimum_required(VERSION 3.20)
# ITK's HDF5 module needs the C language enabled (see docs/ARCHITECTURE.md).
project(anatex VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

option(ANATEX_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ANATEX_BUILD_BENCH "Build the benchmarks" ON)
# Hardening builds (docs/hardening.md):
#  * ANATEX_SANITIZE=address,undefined: every target built with these sanitizers, a report
#    aborts the program (make test-asan, build-asan/);
#  * ANATEX_FUZZ=ON (clang only): the libFuzzer targets of fuzz/ and only the parts of the
#    library they call, with ASan and UBSan (make fuzz, build-fuzz/); nothing else is built.
set(ANATEX_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined")
option(ANATEX_FUZZ "Build only the libFuzzer targets (fuzz/); needs clang" OFF)
if(ANATEX_SANITIZE)
  add_compile_options(-fsanitize=${ANATEX_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer -g1)
  add_link_options(-fsanitize=${ANATEX_SANITIZE})
  # ITK's own template itk::ConstNeighborhoodIterator (instantiated by the distance maps)
  # offsets a null pointer at its boundary; UBSan's pointer-overflow check is off in that
  # one ITK unit only (docs/hardening.md, Sanitizers).
  set_source_files_properties(${CMAKE_SOURCE_DIR}/src/coords/distance_map_itk.cpp
                              PROPERTIES COMPILE_OPTIONS "-fno-sanitize=pointer-overflow")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)  # the library's warnings (core/log.h), confined to src/core/log.cpp
find_package(CLI11 REQUIRED)
find_package(nanoflann REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
find_package(ZLIB REQUIRED)
find_package(ITK 5.2 REQUIRED COMPONENTS ITKCommon ITKIOImageBase ITKIONIFTI ITKIONRRD
             ITKIOMeta ITKIOGDCM ITKIOPNG ITKDistanceMap ITKImageIntensity)
include(${ITK_USE_FILE})

if(ANATEX_FUZZ)
  add_subdirectory(fuzz)
  return()
endif()

# ---------------------------------------------------------------- library
# One folder per pipeline stage; every .cpp of a stage folder is part of the library.
set(ANATEX_STAGES core io medial coords phantom synth render pipeline)
set(ANATEX_SOURCES)
foreach(stage ${ANATEX_STAGES})
  file(GLOB stage_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/${stage}/*.cpp)
  list(APPEND ANATEX_SOURCES ${stage_sources})
endforeach()
add_library(anatex STATIC ${ANATEX_SOURCES})
# OpenVDB (io/vdb_io.cpp only): Debian's FindOpenVDB.cmake asks for Boost components the
# package does not depend on, so the library is found directly; its headers need Boost's.
find_library(OPENVDB_LIBRARY openvdb REQUIRED)
find_path(OPENVDB_INCLUDE_DIR openvdb/openvdb.h REQUIRED)  # (in /usr/include: no -I needed)
find_library(IMATH_LIBRARY NAMES Imath-3_1 Imath REQUIRED)
find_package(TBB REQUIRED)
target_include_directories(anatex PUBLIC ${CMAKE_SOURCE_DIR}/include)
target_link_libraries(anatex PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json fmt::fmt
                      PRIVATE spdlog::spdlog nanoflann::nanoflann PkgConfig::STB ZLIB::ZLIB ${ITK_LIBRARIES}
                              ${OPENVDB_LIBRARY} ${IMATH_LIBRARY} TBB::tbb)
target_compile_options(anatex PRIVATE -Wall -Wextra -Wno-unused-parameter)
target_compile_definitions(anatex PUBLIC ANATEX_VERSION="${PROJECT_VERSION}")

# ---------------------------------------------------------------- CLI
file(GLOB CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/apps/anatex/*.cpp)
add_executable(anatex_cli ${CLI_SOURCES})
set_target_properties(anatex_cli PROPERTIES OUTPUT_NAME anatex RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
target_link_libraries(anatex_cli PRIVATE anatex CLI11::CLI11)
# The 3D Slicer CLI module "Anatex Illustrate" (README, "3D Slicer"): Slicer runs every
# executable of an additional module path with --xml, so the module is its own executable,
# a script calling `anatex slicer`, alone in <build>/slicer-modules/.
file(GENERATE OUTPUT ${CMAKE_BINARY_DIR}/slicer-modules/anatex-slicer
     CONTENT "#!/bin/sh\n# 3D Slicer CLI module Anatex Illustrate (anatex slicer --xml describes it)\nexec \"$<TARGET_FILE:anatex_cli>\" slicer \"$@\"\n"
     FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)

# ---------------------------------------------------------------- tests
if(ANATEX_BUILD_TESTS)
  if(ANATEX_SANITIZE)
    set(ANATEX_TEST_TIMEOUT 1800)
  else()
    set(ANATEX_TEST_TIMEOUT 600)
  endif()
  enable_testing()
  find_package(GTest REQUIRED)
  find_package(tinyxml2 REQUIRED)  # test_cli parses `anatex slicer --xml`
  include(GoogleTest)
  # One test executable per stage folder (tests/<stage>/*.cpp), so a stage builds and runs alone.
  foreach(stage ${ANATEX_STAGES} cli)
    file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/${stage}/*.cpp)
    if(test_sources)
      add_executable(test_${stage} ${test_sources})
      # fuzz/: the fuzz harness, which tests/fuzz_regressions.h replays findings through
      target_link_libraries(test_${stage} PRIVATE anatex GTest::gtest_main ZLIB::ZLIB)
      target_include_directories(test_${stage} PRIVATE ${CMAKE_SOURCE_DIR}/tests ${CMAKE_SOURCE_DIR}/fuzz)
      target_compile_definitions(test_${stage} PRIVATE
        ANATEX_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
        ANATEX_CLI="${CMAKE_BINARY_DIR}/bin/anatex")
      set_target_properties(test_${stage} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
      if(stage STREQUAL "cli")
        target_link_libraries(test_cli PRIVATE tinyxml2::tinyxml2)
        target_compile_definitions(test_cli PRIVATE ANATEX_SLICER_MODULE="${CMAKE_BINARY_DIR}/slicer-modules/anatex-slicer")
      endif()
      add_dependencies(test_${stage} anatex_cli)
      # Passive OpenMP waiting: libgomp's default spinning makes small parallel loops 10-30x
      # slower when the (2-core) machine is shared with other work.
      # A test's limit: 600 s; 1800 s under the sanitizers, which make the heaviest tests
      # (the demo run twice, the TotalSegmentator scene) 3-5x slower, more with two at once.
      gtest_discover_tests(test_${stage} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} DISCOVERY_TIMEOUT 60
                           PROPERTIES TIMEOUT ${ANATEX_TEST_TIMEOUT} ENVIRONMENT "OMP_WAIT_POLICY=passive")
    endif()
  endforeach()
endif()

# ---------------------------------------------------------------- benchmarks
if(ANATEX_BUILD_BENCH)
  file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/*.cpp)
  foreach(src ${BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE anatex)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  endforeach()
endif()

# ---------------------------------------------------------------- web viewer (anatex view)
# niivue comes from npm (viewer/package.json, pinned by viewer/package-lock.json) and is
# installed at build time into <build>/viewer/node_modules, never committed. The step runs
# on every build but returns at once when the install is current; without npm or network it
# only warns (viewer/npm_install.cmake): `anatex view` then fails with a one-line error and
# the viewer test skips. See docs/viewer.md.
find_program(ANATEX_NPM npm)
add_custom_target(anatex_viewer_deps ALL
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR}/viewer -DDST=${CMAKE_BINARY_DIR}/viewer
          -DNPM=${ANATEX_NPM} -P ${CMAKE_SOURCE_DIR}/viewer/npm_install.cmake
  VERBATIM)
add_dependencies(anatex_cli anatex_viewer_deps)
target_compile_definitions(anatex_cli PRIVATE
  ANATEX_NIIVUE_MODULE="${CMAKE_BINARY_DIR}/viewer/node_modules/@niivue/niivue/dist/index.js")
