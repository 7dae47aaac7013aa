add_library(high STATIC high.c)
