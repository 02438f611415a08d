# slipest C runtime: model-agnostic estimator runtime over the generated C of a folder (generated/).
cmake_minimum_required(VERSION 3.20)
project(slipest_runtime VERSION 0.1.0 LANGUAGES C)

set(SLIPEST_GENERATED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../generated" CACHE PATH
    "Folder of generated C (slipest codegen --out DIR)")
set(SLIPEST_PRECISION "double" CACHE STRING "Real type of the build: double or float")
set_property(CACHE SLIPEST_PRECISION PROPERTY STRINGS double float)
set(SLIPEST_MODELS "all" CACHE STRING "Models to compile in (semicolon or comma list), or all")
set(SLIPEST_ESTIMATORS "all" CACHE STRING
    "Generated estimators to compile in (e.g. ekf;smo), or all; the others get SLIPEST_WITH_<EST>=0")
option(SLIPEST_BUILD_TOOLS "Build slip_replay and slip_bench" ON)
option(SLIPEST_BUILD_TESTS "Build the C unit tests (ctest)" ON)
option(SLIPEST_BUILD_SHARED "Also build libslipest_runtime as a shared library for Python (slipest.c, cffi)" OFF)
option(SLIPEST_WERROR "Warnings are errors" ON)
option(SLIPEST_HEALTH_ANY_PROBABILITY
  "Health tests take any gate / divergence probability; OFF: only the model's defaults or 1, no quantile code" ON)
set(SLIPEST_LPF_ORDER_MAX "4" CACHE STRING
    "Largest SMO filter order: 4, or 1 (the lean profile's first order only: no matrix exponential or solve linked)")
set_property(CACHE SLIPEST_LPF_ORDER_MAX PROPERTY STRINGS 4 1)
if(NOT SLIPEST_LPF_ORDER_MAX MATCHES "^[14]$")
  message(FATAL_ERROR "SLIPEST_LPF_ORDER_MAX must be 4 or 1, got '${SLIPEST_LPF_ORDER_MAX}'")
endif()

include(cmake/SlipestModels.cmake)
slipest_collect_models()

if(NOT CMAKE_C_STANDARD)
  set(CMAKE_C_STANDARD 99)
endif()
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

set(SLIPEST_STRICT_FLAGS -Wall -Wextra -pedantic)
if(SLIPEST_WERROR)
  list(APPEND SLIPEST_STRICT_FLAGS -Werror)
endif()

if(SLIPEST_HEALTH_ANY_PROBABILITY)
  set(SLIPEST_HEALTH_ANY_PROBABILITY_01 1)
else()
  set(SLIPEST_HEALTH_ANY_PROBABILITY_01 0)
endif()
set(_cfg_dir "${CMAKE_CURRENT_BINARY_DIR}/include")
configure_file(cmake/slipest_config.h.in "${_cfg_dir}/slipest/slipest_config.h" @ONLY)
configure_file(cmake/slip_models.c.in "${CMAKE_CURRENT_BINARY_DIR}/slip_models.c" @ONLY)

# The generated C is compiled as it is (never edited); CasADi's output is not -pedantic clean.
add_library(slipest_generated OBJECT ${SLIPEST_GENERATED_SOURCES})
target_include_directories(slipest_generated PRIVATE "${SLIPEST_GENERATED_DIR}")
set_target_properties(slipest_generated PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(slipest_generated PRIVATE -w)
target_compile_definitions(slipest_generated PRIVATE ${SLIPEST_GENERATED_DEFINITIONS})

set(SLIPEST_RUNTIME_SOURCES
  src/status.c src/models.c src/health.c src/kalman.c src/smo.c src/lowpass.c src/mhe.c src/command.c
  "${CMAKE_CURRENT_BINARY_DIR}/slip_models.c")
add_library(slipest_runtime ${SLIPEST_RUNTIME_SOURCES} $<TARGET_OBJECTS:slipest_generated>)
add_library(slipest::runtime ALIAS slipest_runtime)
target_include_directories(slipest_runtime PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${_cfg_dir}>
  $<BUILD_INTERFACE:${SLIPEST_GENERATED_DIR}>
  $<INSTALL_INTERFACE:include>
  $<INSTALL_INTERFACE:include/slipest/generated>)
target_include_directories(slipest_runtime PRIVATE src)
# the same switches for every user of the descriptors (slot NULL = estimator not compiled in)
target_compile_definitions(slipest_runtime PUBLIC ${SLIPEST_GENERATED_DEFINITIONS})
target_compile_options(slipest_runtime PRIVATE ${SLIPEST_STRICT_FLAGS})
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  # libm's errno is never read here: sqrt is then the one instruction (no errno wrapper, no call for a
  # negative argument; on a Cortex-M4F newlib's sqrtf wrapper is ~100 bytes); results are the same
  target_compile_options(slipest_generated PRIVATE -fno-math-errno)
  target_compile_options(slipest_runtime PRIVATE -fno-math-errno)
endif()
if(UNIX)
  target_link_libraries(slipest_runtime PUBLIC m)  # libm, by name (the export stays relocatable)
endif()
set_target_properties(slipest_runtime PROPERTIES EXPORT_NAME runtime)

if(SLIPEST_BUILD_TOOLS)
  add_executable(slip_replay tools/slip_replay.c)
  target_link_libraries(slip_replay PRIVATE slipest::runtime)
  target_compile_options(slip_replay PRIVATE ${SLIPEST_STRICT_FLAGS})
  add_executable(slip_bench tools/slip_bench.c)
  target_link_libraries(slip_bench PRIVATE slipest::runtime)
  target_compile_options(slip_bench PRIVATE ${SLIPEST_STRICT_FLAGS})
endif()

if(SLIPEST_BUILD_SHARED)
  include(cmake/SlipestShared.cmake)
endif()

if(SLIPEST_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# -- install + export: find_package(slipest_runtime) gives slipest::runtime ----------------------
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS slipest_runtime EXPORT slipest_runtimeTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES include/slipest/slipest.h "${_cfg_dir}/slipest/slipest_config.h"
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/slipest)
install(FILES ${SLIPEST_GENERATED_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/slipest/generated)
if(SLIPEST_BUILD_TOOLS)
  install(TARGETS slip_replay slip_bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(EXPORT slipest_runtimeTargets NAMESPACE slipest::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/slipest_runtime)
configure_package_config_file(cmake/slipest_runtimeConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/slipest_runtimeConfig.cmake"
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/slipest_runtime)
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/slipest_runtimeConfigVersion.cmake"
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/slipest_runtimeConfig.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/slipest_runtimeConfigVersion.cmake"
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/slipest_runtime)
