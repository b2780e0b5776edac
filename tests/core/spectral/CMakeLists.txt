perfuse_add_gtest(spectral_test
  spectrum_test.cpp
  kubelka_munk_test.cpp
  monte_carlo_test.cpp
  photon_lanes_test.cpp
  path_length_histogram_test.cpp
  skin_lut_test.cpp
  albedo_test.cpp
  skin_fit_test.cpp)
# The Monte Carlo where the photon lanes do not run (PERFUSE_SIMD=sse): the scalar kernel by default,
# the lanes' tests skipped, kLanes refused with its reason.
add_test(NAME spectral_test_baseline_kernels COMMAND spectral_test --gtest_filter=MonteCarlo.*:PhotonLanes.*)
set_tests_properties(spectral_test_baseline_kernels PROPERTIES ENVIRONMENT "PERFUSE_SIMD=sse" LABELS cpp)
