# SocketCAN for real: Debian's own kernel (AF_CAN, vcan as modules; the host kernel has neither)
# booted under qemu with a minimal initramfs, in which hapnet-drives and hapnet-slave run on
# socketcan:vcan0 while candump records the bus. Needs qemu-system-x86, busybox-static, cpio and
# can-utils (installed with apt-get when missing and root) and the kernel package from the Debian
# mirror (cached in build/qemu-cache); exit code 77 (skipped) when they cannot be obtained.
# Alone: ctest --test-dir build -R socketcan_qemu --output-on-failure
add_test(NAME socketcan_qemu
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_socketcan_qemu.py
                 --build ${PROJECT_BINARY_DIR} --source ${PROJECT_SOURCE_DIR}
                 --cache ${PROJECT_BINARY_DIR}/qemu-cache)
set_tests_properties(socketcan_qemu PROPERTIES
                     SKIP_RETURN_CODE 77 RUN_SERIAL TRUE LABELS "socketcan;integration" TIMEOUT 400)
