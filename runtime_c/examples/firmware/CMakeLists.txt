# slipest firmware example: the runtime + generated code of one model on a bare-metal Cortex-M
# (MPS2 boards under qemu), or the same main.c on the host (the reference the tests compare with).
#
#   cross:  cmake -S runtime_c/examples/firmware -B build-m4f \
#                 -DCMAKE_TOOLCHAIN_FILE=runtime_c/cmake/arm-none-eabi.cmake -DSLIPEST_ARM_CPU=cortex-m4f \
#                 -DSLIPEST_PYTHON=.venv/bin/python
#           cmake --build build-m4f
#           qemu-system-arm -M mps2-an386 -nographic -semihosting-config enable=on,target=native \
#                 -kernel build-m4f/fw.elf
#   host:   cmake -S runtime_c/examples/firmware -B build-host -DSLIPEST_PRECISION=float ... (no toolchain)
#
# The scenario (scenario_data.c) is written into the build folder by make_scenario_data.py with
# SLIPEST_PYTHON (a Python with slipest installed).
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
# only the estimators the firmware runs: the model descriptor then references no other generated code
set(SLIPEST_ESTIMATORS "ekf;smo" CACHE STRING "Generated estimators to compile in")
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../.. slipest_runtime)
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
if(CMAKE_CROSSCOMPILING)
  add_executable(fw main.c platform_mps2.c "${_data}")
  set_target_properties(fw PROPERTIES SUFFIX ".elf")
  target_link_options(fw PRIVATE -nostartfiles -T "${CMAKE_CURRENT_SOURCE_DIR}/mps2.ld"
                      "-Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/fw.map")
  set_target_properties(fw PROPERTIES LINK_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/mps2.ld")
  target_link_libraries(fw PRIVATE slipest::runtime m)
  add_custom_command(TARGET fw POST_BUILD COMMAND "${CMAKE_SIZE}" "$<TARGET_FILE:fw>" VERBATIM)
else()
  add_executable(fw main.c platform_host.c "${_data}")
  target_link_libraries(fw PRIVATE slipest::runtime)
endif()
target_include_directories(fw PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_options(fw PRIVATE ${_fw_flags})
