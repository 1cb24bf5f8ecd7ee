# Integration tests: the real executables as separate processes over Cyclone DDS on loopback,
# written for pytest (conftest.py has the options and fixtures, itest.py the shared helpers).
# Each test uses its own DDS domain and topic prefix; they run serially because they measure
# timing. Alone: ctest --test-dir build -L integration --output-on-failure
# A script whose tests were all skipped exits 77 (conftest.py), CTest's SKIP_RETURN_CODE below.
function(hapnet_integration_test name script)
  add_test(NAME ${name}
           COMMAND /usr/bin/python3 -m pytest -q -s -rfEs -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/${script}
                   --build ${PROJECT_BINARY_DIR} --source ${PROJECT_SOURCE_DIR})
endfunction()

hapnet_integration_test(loopback_three_processes test_loopback.py)
hapnet_integration_test(watchdog_kill_and_restart test_watchdog.py)
set_tests_properties(loopback_three_processes watchdog_kill_and_restart
                     PROPERTIES RUN_SERIAL TRUE LABELS integration TIMEOUT 120 SKIP_RETURN_CODE 77)
hapnet_integration_test(can_system test_can_system.py)
set_tests_properties(can_system PROPERTIES RUN_SERIAL TRUE LABELS "integration;can" TIMEOUT 240
                     SKIP_RETURN_CODE 77)
hapnet_integration_test(link_emulator test_emulator.py)
set_tests_properties(link_emulator PROPERTIES RUN_SERIAL TRUE LABELS integration TIMEOUT 120)
hapnet_integration_test(latency_run test_latency_run.py)
set_tests_properties(latency_run PROPERTIES RUN_SERIAL TRUE LABELS integration TIMEOUT 120)
# Two hosts on one machine: network namespaces and veth (root); skipped (77) where impossible.
hapnet_integration_test(two_host_netns test_two_host.py)
set_tests_properties(two_host_netns PROPERTIES RUN_SERIAL TRUE LABELS "integration;two-host"
                     TIMEOUT 240 SKIP_RETURN_CODE 77)
# DDS Security: intruders never reach a secured slave; tampered documents stop the start-up.
hapnet_integration_test(dds_security test_security.py)
set_tests_properties(dds_security PROPERTIES RUN_SERIAL TRUE LABELS "integration;security"
                     TIMEOUT 150)
# Issue 10's goals as tests: the pair at 10 kHz (loss, safe entries, steady-grasp tracking), and
# the pair at 1 and 10 kHz under a compile load on every core; the latter needs SCHED_FIFO and
# is skipped (77) without it.
hapnet_integration_test(pair_10khz test_pair_10khz.py)
# The timing tests report themselves skipped (77) when they failed while cyclictest beside them
# saw the machine stall a real-time thread for 40 ms or more (conftest.py, stall_probe).
set_tests_properties(pair_10khz PROPERTIES RUN_SERIAL TRUE LABELS integration TIMEOUT 120
                     SKIP_RETURN_CODE 77)
hapnet_integration_test(pair_under_load test_pair_under_load.py)
set_tests_properties(pair_under_load PROPERTIES RUN_SERIAL TRUE LABELS "integration;load"
                     TIMEOUT 150 SKIP_RETURN_CODE 77)
hapnet_integration_test(delay_compensation test_delay_compensation.py)
set_tests_properties(delay_compensation PROPERTIES RUN_SERIAL TRUE LABELS integration TIMEOUT 120)
hapnet_integration_test(recording_survives_kill test_recording_kill.py)
set_tests_properties(recording_survives_kill PROPERTIES RUN_SERIAL TRUE LABELS integration
                     TIMEOUT 120)
# Deadband coding over DDS: 95% fewer samples counted by the receiving nodes, the findings hold.
hapnet_integration_test(deadband_dds test_deadband.py)
# The whole paper scenario (29 s): left to CI with the other long ones (label long).
set_tests_properties(deadband_dds PROPERTIES RUN_SERIAL TRUE LABELS "integration;long" TIMEOUT 120)
hapnet_integration_test(modal_dds test_modal_dds.py)
set_tests_properties(modal_dds PROPERTIES RUN_SERIAL TRUE LABELS "integration;long" TIMEOUT 120)
# The telemetry path: a late analyzer, stopped for 1 s, still records every cycle.
hapnet_integration_test(telemetry_lossless test_telemetry.py)
set_tests_properties(telemetry_lossless PROPERTIES RUN_SERIAL TRUE LABELS integration TIMEOUT 120
                     SKIP_RETURN_CODE 77)
# Loss injected by Cyclone DDS itself (Internal/Test/XmitLossiness), not by hapnet's emulator.
hapnet_integration_test(faults_below_hapnet test_faults.py)
set_tests_properties(faults_below_hapnet PROPERTIES RUN_SERIAL TRUE LABELS integration TIMEOUT 120)
# The live dashboard in a real browser (headless chromium + selenium); skipped (77) without one.
hapnet_integration_test(dashboard_browser test_dashboard.py)
set_tests_properties(dashboard_browser PROPERTIES RUN_SERIAL TRUE LABELS "integration;browser"
                     TIMEOUT 180 SKIP_RETURN_CODE 77)
# A second DDS implementation on the wire (Fast DDS from the same IDL): skipped (77) without it.
hapnet_integration_test(interop_fastdds test_interop.py)
set_tests_properties(interop_fastdds PROPERTIES RUN_SERIAL TRUE LABELS "integration;interop"
                     TIMEOUT 150 SKIP_RETURN_CODE 77)

# The kernel delays every packet of the slave's namespaced host (NFQUEUE and
# hapnet-test-netdelay): no netem here. Left to .ci/run (label netdelay) with the other long ones.
hapnet_integration_test(network_delay test_network_delay.py)
set_tests_properties(network_delay PROPERTIES RUN_SERIAL TRUE LABELS "integration;two-host;netdelay"
                     TIMEOUT 200 SKIP_RETURN_CODE 77)
# A long but steady link: 50 ms each way, model mediation, the paper scenario at 1 and 10 kHz.
hapnet_integration_test(long_steady_link test_long_link.py)
set_tests_properties(long_steady_link PROPERTIES RUN_SERIAL TRUE
                     LABELS "integration;two-host;netdelay" TIMEOUT 300 SKIP_RETURN_CODE 77)

# The tests whose checks measure real time (detection and recovery times, loss and overruns at
# 10 kHz, delays, rows recorded per second): only these are retried by deploy/test.sh, because
# this class of shared VM sometimes stalls a vCPU for 10-100 ms. The others (security, interop,
# the installed package) and every unit and physics test run once.
set_property(TEST loopback_three_processes watchdog_kill_and_restart can_system link_emulator
                  latency_run two_host_netns pair_10khz pair_under_load delay_compensation
                  recording_survives_kill faults_below_hapnet dashboard_browser network_delay
                  long_steady_link telemetry_lossless deadband_dds modal_dds
             APPEND PROPERTY LABELS timing)
