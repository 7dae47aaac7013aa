# tests of the ave command-line program
