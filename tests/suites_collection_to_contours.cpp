// The suites of collections and contours, as one translation unit (see suites_foundation.cpp).
#include "test_collection.cpp"
#include "test_contour.cpp"
#include "test_subset.cpp"
