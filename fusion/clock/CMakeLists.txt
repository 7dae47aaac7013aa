# ave_fusion_clock: device -> host clock models (lower-envelope fit).
ave_library(ave_fusion_clock
  SOURCES src/clock_model.cpp
  PUBLIC_DEPS ave_base_core ave_base_options
  PRIVATE_DEPS fmt::fmt)
