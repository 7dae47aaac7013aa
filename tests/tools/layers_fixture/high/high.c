int high(void) { return 1; }
