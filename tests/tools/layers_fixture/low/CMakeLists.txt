add_library(low STATIC low.c)
