add_library(ave_high STATIC high.c)
