add_library(ave_low STATIC low.c)
