retex_add_test(NAME solve_tests
  SOURCES multigrid_test.cpp
  LIBS retex_solve)
