# ave_fusion_clock: device -> host clock models (lower-envelope fit), and the key=value option
# text that every fusion module prints and parses.
ave_library(ave_fusion_clock
  SOURCES src/clock_model.cpp src/key_value_text.cpp
  PUBLIC_DEPS ave_base_core
  PRIVATE_DEPS fmt::fmt)
