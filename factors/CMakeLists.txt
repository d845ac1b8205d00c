fmc_add_library(fmc_factors
  SOURCES factor_type.cpp pose_factors.cpp bundle_tag_factor.cpp imu_preintegration.cpp
    stereo_reprojection_factor.cpp registries.cpp state_kind.cpp tag_photometric_factor.cpp
    marginalization_prior.cpp anchored_bundle_tag_factor.cpp
  DEPS fmc_core ${CMAKE_DL_LIBS})
