perfuse_add_gtest(spectral_test
  spectrum_test.cpp
  kubelka_munk_test.cpp
  monte_carlo_test.cpp
  path_length_histogram_test.cpp
  skin_lut_test.cpp
  albedo_test.cpp
  skin_fit_test.cpp)
