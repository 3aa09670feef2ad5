retex_add_test(NAME solve_tests
  SOURCES multigrid_test.cpp
  LIBS retex_solve)
# Thin-plate RBF interpolation (lib/solve/thin_plate).
retex_add_test(NAME solve_thin_plate_tests SOURCES thin_plate_test.cpp LIBS retex_solve)
