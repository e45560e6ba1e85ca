#define BOOST_TEST_MODULE vc3d_nerf_tests
#include <boost/test/unit_test.hpp>
