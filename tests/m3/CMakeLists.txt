# The portable cores on the target's instruction set: vectors.cpp built for
# a Cortex-M3 (QEMU's lm3s6965evb, with its own vector table and linker
# script), linked with the cores exactly as the firmware links them.
# run-m3-vectors.sh configures it with the arm-none-eabi toolchain file.
cmake_minimum_required(VERSION 3.25)
project(imufuse_m3_vectors LANGUAGES C CXX)
include(${CMAKE_CURRENT_SOURCE_DIR}/../../drivers/lpc1768/cmake/portable-cores.cmake)

add_executable(m3_vectors.elf vectors.cpp m3_main.cpp lm3s6965_startup.cpp
                             ${IMUFUSE_ROOT}/drivers/lpc1768/src/onchip_fusion.cpp
                             ${IMUFUSE_ROOT}/drivers/lpc1768/src/firmware_loop.cpp)
target_include_directories(m3_vectors.elf PRIVATE ${IMUFUSE_ROOT}/drivers/lpc1768/include)
target_link_libraries(m3_vectors.elf PRIVATE imufuse_fusion_core imufuse_drivers_core)
target_link_options(m3_vectors.elf PRIVATE -T${CMAKE_CURRENT_SOURCE_DIR}/lm3s6965.ld -nostartfiles
                    --specs=nano.specs --specs=nosys.specs -u _printf_float -Wl,--wrap=malloc)
imufuse_warnings(m3_vectors.elf)
