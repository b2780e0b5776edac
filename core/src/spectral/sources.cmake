# The spectral module. Its data tables (core/data/spectra/*.csv, facts with their citations) are
# compiled into the library, so it works wherever it is copied.
set(PERFUSE_SPECTRA_DIR ${CMAKE_CURRENT_LIST_DIR}/../../data/spectra)
file(READ ${PERFUSE_SPECTRA_DIR}/haemoglobin_molar_extinction.csv PERFUSE_SPECTRA_HAEMOGLOBIN)
file(READ ${PERFUSE_SPECTRA_DIR}/cie1931_2deg_observer.csv PERFUSE_SPECTRA_CIE_OBSERVER)
file(READ ${PERFUSE_SPECTRA_DIR}/cie_illuminants.csv PERFUSE_SPECTRA_CIE_ILLUMINANTS)
configure_file(${CMAKE_CURRENT_LIST_DIR}/builtin_spectra.cpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_spectra.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${PERFUSE_SPECTRA_DIR}/haemoglobin_molar_extinction.csv
             ${PERFUSE_SPECTRA_DIR}/cie1931_2deg_observer.csv
             ${PERFUSE_SPECTRA_DIR}/cie_illuminants.csv)

target_sources(${PERFUSE_MODULE_TARGET} PRIVATE
  ${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_spectra.cpp
  ${CMAKE_CURRENT_LIST_DIR}/spectrum.cpp
  ${CMAKE_CURRENT_LIST_DIR}/spectral_table.cpp
  ${CMAKE_CURRENT_LIST_DIR}/absorption.cpp
  ${CMAKE_CURRENT_LIST_DIR}/scattering.cpp
  ${CMAKE_CURRENT_LIST_DIR}/skin_parameters.cpp
  ${CMAKE_CURRENT_LIST_DIR}/kubelka_munk.cpp
  ${CMAKE_CURRENT_LIST_DIR}/monte_carlo.cpp
  ${CMAKE_CURRENT_LIST_DIR}/photon_lanes.cpp
  ${CMAKE_CURRENT_LIST_DIR}/photon_lane_probes.cpp
  ${CMAKE_CURRENT_LIST_DIR}/path_length_histogram.cpp
  ${CMAKE_CURRENT_LIST_DIR}/monte_carlo_reflectance.cpp
  ${CMAKE_CURRENT_LIST_DIR}/camera_response.cpp
  ${CMAKE_CURRENT_LIST_DIR}/light_spectrum.cpp
  ${CMAKE_CURRENT_LIST_DIR}/tristimulus.cpp
  ${CMAKE_CURRENT_LIST_DIR}/skin_lut.cpp
  ${CMAKE_CURRENT_LIST_DIR}/albedo.cpp
  ${CMAKE_CURRENT_LIST_DIR}/skin_presets.cpp
  ${CMAKE_CURRENT_LIST_DIR}/skin_fit.cpp)
target_link_libraries(${PERFUSE_MODULE_TARGET} PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json)
