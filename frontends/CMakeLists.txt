fmc_add_library(fmc_frontends
  SOURCES euroc_dataset.cpp
  DEPS fmc_core)
