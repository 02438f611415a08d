# slipest firmware example: the runtime + generated code of one model on a bare-metal Cortex-M
# (MPS2 boards under qemu), or the same main.c on the host (the reference the tests compare with).
#
#   cross:  cmake -S examples/firmware -B build-m4f \
#                 -DCMAKE_TOOLCHAIN_FILE=runtime_c/cmake/arm-none-eabi.cmake -DSLIPEST_ARM_CPU=cortex-m4f \
#                 -DSLIPEST_PYTHON=.venv/bin/python
#           cmake --build build-m4f
#           qemu-system-arm -M mps2-an386 -nographic -semihosting-config enable=on,target=native \
#                 -kernel build-m4f/fw.elf
#   host:   cmake -S examples/firmware -B build-host -DSLIPEST_PRECISION=float ... (no toolchain)
#
# The scenario (scenario_data.c) is written into the build folder by make_scenario_data.py with
# SLIPEST_PYTHON (a Python with slipest installed). The example lives in examples/, not in runtime_c/,
# because its build runs Python (the scenario), which runtime_c/ never does.
#
# The MHE: its generated stage functions are in generated/ like the other estimators' (their size does
# not depend on the window); FW_MHE_WINDOW sizes its buffers (SLIPEST_MHE_N_MAX) and is the window
# main.c configures. -DFW_MHE_WINDOW=0: no MHE compiled in (EKF and SMO only).
# -DFW_SMO_PROFILE=lean: the lean SMO (slipest codegen --smo-profile lean) generated at configure time
# into <build>/generated-smo-lean, with the EKF (and the MHE), and the model built from that folder; the
# runtime then has first-order filters only (SLIPEST_LPF_ORDER_MAX=1).
cmake_minimum_required(VERSION 3.20)
project(slipest_firmware LANGUAGES C)

set(SLIPEST_PYTHON "python3" CACHE FILEPATH "Python with slipest installed (writes the scenario data)")
set(FW_SCENARIO "p001_gradual_cornering" CACHE STRING "Scenario embedded in the firmware")
set(FW_DURATION "2.0" CACHE STRING "Seconds of the scenario")
set(FW_NOISE "gaussian" CACHE STRING "Noise model of the scenario")
set(FW_SEED "0" CACHE STRING "Noise seed of the scenario")

# the runtime library only: no host tools, no C tests; the one model the scenario needs
set(SLIPEST_BUILD_TOOLS OFF CACHE BOOL "" FORCE)
set(SLIPEST_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(SLIPEST_MODELS "skid_steer" CACHE STRING "Models to compile in")
# main.c and control_loop.c take the health defaults: their thresholds from the descriptor, no quantile
# code (erfc, exp, log) linked: docs/bench/cortex-m-minsizerel.md lists what is
set(SLIPEST_HEALTH_ANY_PROBABILITY OFF CACHE BOOL "Health tests take any probability (runtime_c)")
set(FW_MHE_WINDOW "10" CACHE STRING "Window N of the firmware's MHE; 0: no MHE")
option(FW_MHE_RTI "The firmware's MHE in its real-time iteration mode (one Gauss-Newton iteration per step)" OFF)
set(FW_SMO_PROFILE "full" CACHE STRING "The SMO's profile (slipest codegen --smo-profile): full or lean; lean is \
generated into the build folder")
set(SLIPEST_GENERATED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../../generated" CACHE PATH
    "Folder of generated C (slipest codegen --out DIR)")
if(NOT FW_MHE_WINDOW MATCHES "^[0-9]+$")
  message(FATAL_ERROR "FW_MHE_WINDOW must be 0 (no MHE) or a window length >= 1, got '${FW_MHE_WINDOW}'")
endif()
if(NOT FW_SMO_PROFILE MATCHES "^(full|lean)$")
  message(FATAL_ERROR "FW_SMO_PROFILE must be full or lean, got '${FW_SMO_PROFILE}'")
endif()
if(FW_SMO_PROFILE STREQUAL "lean")
  if(NOT DEFINED SLIPEST_PRECISION)
    set(SLIPEST_PRECISION "double")
  endif()
  set(_fw_generated "${CMAKE_CURRENT_BINARY_DIR}/generated-smo-lean")
  string(REPLACE ";" "," _fw_models "${SLIPEST_MODELS}")
  if(FW_MHE_WINDOW GREATER 0)
    set(_fw_estimators "ekf,smo,mhe")
  else()
    set(_fw_estimators "ekf,smo")
  endif()
  execute_process(
    COMMAND "${SLIPEST_PYTHON}" -m slipest codegen --model "${_fw_models}" --estimators "${_fw_estimators}" --smo-profile lean
            --precision "${SLIPEST_PRECISION}" --out "${_fw_generated}"
    RESULT_VARIABLE _rc OUTPUT_VARIABLE _out ERROR_VARIABLE _err)
  if(NOT _rc EQUAL 0)
    message(FATAL_ERROR "generating the lean SMO failed (${_rc}):\n${_out}${_err}")
  endif()
  set(SLIPEST_GENERATED_DIR "${_fw_generated}")
  # the lean SMO's filters are first order: no general filter design (matrix exponential, solve) linked
  set(SLIPEST_LPF_ORDER_MAX "1" CACHE STRING "Largest SMO filter order (runtime_c)" FORCE)
else()
  set(SLIPEST_LPF_ORDER_MAX "4" CACHE STRING "Largest SMO filter order (runtime_c)" FORCE) # a folder once lean
endif()
if(FW_MHE_WINDOW GREATER 0)
  # only the estimators the firmware runs: the descriptor then references no other generated code
  set(SLIPEST_ESTIMATORS "ekf;smo;mhe" CACHE STRING "Generated estimators to compile in" FORCE)
  set(SLIPEST_MHE_N_MAX "${FW_MHE_WINDOW}" CACHE STRING "MHE window buffers" FORCE)
else()
  set(SLIPEST_ESTIMATORS "ekf;smo" CACHE STRING "Generated estimators to compile in" FORCE)
endif()
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../../runtime_c slipest_runtime)
if(CMAKE_CROSSCOMPILING)
  # static firmware: no position-independent code (runtime_c asks for it for shared consumers)
  set_target_properties(slipest_generated PROPERTIES POSITION_INDEPENDENT_CODE OFF)
endif()

set(_data "${CMAKE_CURRENT_BINARY_DIR}/scenario_data.c")
add_custom_command(OUTPUT "${_data}" "${CMAKE_CURRENT_BINARY_DIR}/scenario.csv"
  COMMAND "${SLIPEST_PYTHON}" "${CMAKE_CURRENT_SOURCE_DIR}/make_scenario_data.py" --out "${_data}"
          --csv "${CMAKE_CURRENT_BINARY_DIR}/scenario.csv" --scenario "${FW_SCENARIO}"
          --duration "${FW_DURATION}" --noise "${FW_NOISE}" --seed "${FW_SEED}"
  DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/make_scenario_data.py"
  COMMENT "scenario ${FW_SCENARIO} (${FW_DURATION} s) -> scenario_data.c"
  VERBATIM)

set(_fw_flags -Wall -Wextra -pedantic -Werror)
# the scenario and the board support, compiled once for both programs (one target owns the generated
# scenario_data.c: two targets listing it would run make_scenario_data.py twice, racing, in a parallel build)
if(CMAKE_CROSSCOMPILING)
  add_library(fw_common OBJECT platform_mps2.c "${_data}")
else()
  add_library(fw_common OBJECT platform_host.c "${_data}")
endif()
target_link_libraries(fw_common PRIVATE slipest::runtime)
target_include_directories(fw_common PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_options(fw_common PRIVATE ${_fw_flags})
# fw: the scenario through every estimator, printed; control_loop (control_loop.c, skid_steer only): the
# README's fixed-rate EKF + SMO loop, what a controller running those two links in
set(_fw_programs fw)
if(SLIPEST_MODELS STREQUAL "skid_steer")
  list(APPEND _fw_programs control_loop)
endif()
foreach(_prog IN LISTS _fw_programs)
  set(_main main.c)
  if(_prog STREQUAL "control_loop")
    set(_main control_loop.c)
  endif()
  add_executable(${_prog} ${_main} $<TARGET_OBJECTS:fw_common>)
  if(CMAKE_CROSSCOMPILING)
    set_target_properties(${_prog} PROPERTIES SUFFIX ".elf")
    target_link_options(${_prog} PRIVATE -nostartfiles -T "${CMAKE_CURRENT_SOURCE_DIR}/mps2.ld"
                        "-Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/${_prog}.map")
    set_target_properties(${_prog} PROPERTIES LINK_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/mps2.ld")
    target_link_libraries(${_prog} PRIVATE slipest::runtime m)
    add_custom_command(TARGET ${_prog} POST_BUILD COMMAND "${CMAKE_SIZE}" "$<TARGET_FILE:${_prog}>" VERBATIM)
  else()
    target_link_libraries(${_prog} PRIVATE slipest::runtime)
  endif()
  target_include_directories(${_prog} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_compile_options(${_prog} PRIVATE ${_fw_flags})
  target_compile_definitions(${_prog} PRIVATE FW_MHE_RTI=$<BOOL:${FW_MHE_RTI}>)
endforeach()
