# C unit tests of the runtime (ctest). Every compiled-in model is exercised.
add_executable(test_runtime test_runtime.c)
target_link_libraries(test_runtime PRIVATE slipest::runtime)
target_compile_options(test_runtime PRIVATE ${SLIPEST_STRICT_FLAGS})
add_test(NAME runtime_unit COMMAND test_runtime)
