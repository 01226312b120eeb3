# Build file for a controller exported by `furutalab export` (docs/codegen.md).
#
#   furutalab export --controller ofsmc_do --rig paper-rig --precision float32 --vectors 300 --out gen/
#   cmake -S firmware/exported_controller -B build -DFURUTA_CTRL_DIR=gen     # host
#   cmake -S firmware/exported_controller -B build-m4 -DFURUTA_CTRL_DIR=gen \
#         -DCMAKE_TOOLCHAIN_FILE=firmware/exported_controller/arm-none-eabi.cmake   # Cortex-M4F
#   cmake --build build && ctest --test-dir build        # the self-test, where it can run
#
# Targets: the static library `${FURUTA_CTRL_PREFIX}` (link it into the firmware) and, when the export has test
# vectors (<prefix>_test.c), the executable `${FURUTA_CTRL_PREFIX}_selftest` (host: a ctest test).
cmake_minimum_required(VERSION 3.13)
project(furuta_ctrl C)

set(FURUTA_CTRL_DIR "${CMAKE_CURRENT_SOURCE_DIR}" CACHE PATH "directory of the exported <prefix>.h/.c")
set(FURUTA_CTRL_PREFIX "furuta_ctrl" CACHE STRING "the --prefix of the export")
get_filename_component(FURUTA_CTRL_DIR "${FURUTA_CTRL_DIR}" ABSOLUTE BASE_DIR "${CMAKE_BINARY_DIR}")
set(src "${FURUTA_CTRL_DIR}/${FURUTA_CTRL_PREFIX}.c")
if(NOT EXISTS "${src}")
  message(FATAL_ERROR "${src} not found: run `furutalab export ... --out ${FURUTA_CTRL_DIR}` first")
endif()

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_EXTENSIONS OFF)
# The export equals the simulated controller only without fused multiply-adds and fast-math (docs/codegen.md).
set(furuta_ctrl_flags -ffp-contract=off -fno-fast-math -Wall -Wextra -pedantic)

add_library(${FURUTA_CTRL_PREFIX} STATIC "${src}")
target_include_directories(${FURUTA_CTRL_PREFIX} PUBLIC "${FURUTA_CTRL_DIR}")
target_compile_options(${FURUTA_CTRL_PREFIX} PRIVATE ${furuta_ctrl_flags})
if(NOT MSVC)
  target_link_libraries(${FURUTA_CTRL_PREFIX} PUBLIC m)  # libm: sin, cos, tanh, sqrt, floor
endif()

set(vectors "${FURUTA_CTRL_DIR}/${FURUTA_CTRL_PREFIX}_test.c")
if(EXISTS "${vectors}")
  set(main "${CMAKE_BINARY_DIR}/selftest_main.c")
  file(WRITE "${main}" "#include <stdio.h>\n#include \"${FURUTA_CTRL_PREFIX}.h\"\n"
       "int main(void)\n{\n    int bad = ${FURUTA_CTRL_PREFIX}_selftest();\n"
       "    printf(\"${FURUTA_CTRL_PREFIX}_selftest: %d mismatches\\n\", bad);\n    return bad != 0;\n}\n")
  add_executable(${FURUTA_CTRL_PREFIX}_selftest "${main}" "${vectors}")
  target_compile_options(${FURUTA_CTRL_PREFIX}_selftest PRIVATE ${furuta_ctrl_flags})
  target_link_libraries(${FURUTA_CTRL_PREFIX}_selftest PRIVATE ${FURUTA_CTRL_PREFIX})
  if(NOT CMAKE_CROSSCOMPILING)
    enable_testing()
    add_test(NAME ${FURUTA_CTRL_PREFIX}_selftest COMMAND ${FURUTA_CTRL_PREFIX}_selftest)
  endif()
endif()
