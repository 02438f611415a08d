# C unit tests of the runtime (ctest). Every compiled-in model is exercised.
add_executable(test_runtime test_runtime.c)
target_link_libraries(test_runtime PRIVATE slipest::runtime)
target_compile_options(test_runtime PRIVATE ${SLIPEST_STRICT_FLAGS})
add_test(NAME runtime_unit COMMAND test_runtime)

# The float build's math against the double libm (max ulp, special values), in every build: it is
# compiled here with the strict flags (the generated objects of the library are built with -w).
if(EXISTS "${SLIPEST_GENERATED_DIR}/slip_math_f.c")
  add_executable(test_math_f test_math_f.c "${SLIPEST_GENERATED_DIR}/slip_math_f.c")
  target_include_directories(test_math_f PRIVATE "${SLIPEST_GENERATED_DIR}")
  target_compile_options(test_math_f PRIVATE ${SLIPEST_STRICT_FLAGS})
  if(UNIX)
    target_link_libraries(test_math_f PRIVATE m)
  endif()
  add_test(NAME math_f COMMAND test_math_f)
endif()
