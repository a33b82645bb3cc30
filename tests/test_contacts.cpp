#include <gtest/gtest.h>
#include "agglo/simulation.hpp"
TEST(Build, Links) { SUCCEED(); }
