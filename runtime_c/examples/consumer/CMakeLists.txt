# Example: a project of your own using the installed slipest runtime.
#   cmake -S runtime_c -B build && cmake --build build && cmake --install build --prefix /opt/slipest
#   cmake -S runtime_c/examples/consumer -B cbuild -DCMAKE_PREFIX_PATH=/opt/slipest && cmake --build cbuild
cmake_minimum_required(VERSION 3.20)
project(slipest_consumer LANGUAGES C)
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)

find_package(slipest_runtime 0.1 REQUIRED)
message(STATUS "slipest runtime: precision ${SLIPEST_RUNTIME_PRECISION}, models ${SLIPEST_RUNTIME_MODELS}")

add_executable(consumer main.c)
target_link_libraries(consumer PRIVATE slipest::runtime)
target_compile_options(consumer PRIVATE -Wall -Wextra -Werror -pedantic)
