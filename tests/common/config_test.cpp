#include "config.h"

#include <boost/test/unit_test.hpp>

using vc3d::tools::Config;
using vc3d::tools::ConfigError;

BOOST_AUTO_TEST_SUITE(config)

BOOST_AUTO_TEST_CASE(reads_nested_values_and_lists) {
  Config c = Config::from_string("data:\n  image_size: [256, 128]\nsampler:\n  n: 64\n");
  BOOST_TEST(c.get<int>("sampler.n") == 64);
  const auto size = c.get<std::vector<int>>("data.image_size");
  BOOST_TEST(size == (std::vector<int>{256, 128}), boost::test_tools::per_element());
  BOOST_CHECK_NO_THROW(c.check_all_used());
}

BOOST_AUTO_TEST_CASE(unknown_key_is_named) {
  Config c = Config::from_string("a: 1\nb:\n  typo: 2\n");
  c.get<int>("a");
  try {
    c.check_all_used();
    BOOST_FAIL("expected ConfigError");
  } catch (const ConfigError& e) {
    BOOST_TEST(std::string(e.what()).find("'b.typo'") != std::string::npos);
  }
}

BOOST_AUTO_TEST_CASE(overrides_replace_and_add_values) {
  Config c = Config::from_string("a:\n  b: 1\n");
  c.set("a.b=5");
  c.set("a.c=[1, 2]");
  c.set("d.e=hello");
  BOOST_TEST(c.get<int>("a.b") == 5);
  BOOST_TEST(c.get<std::vector<int>>("a.c").size() == 2u);
  BOOST_TEST(c.get<std::string>("d.e") == "hello");
  BOOST_CHECK_THROW(c.set("novalue"), ConfigError);
  BOOST_CHECK_THROW(c.set("a.b.x=1"), ConfigError);  // a.b is a value, not a section
}

BOOST_AUTO_TEST_CASE(defaults_are_recorded_in_the_resolved_config) {
  Config c = Config::from_string("a: 1\n");
  BOOST_TEST(c.get<int>("x.y", 7) == 7);
  BOOST_CHECK_NO_THROW(c.get<int>("a"));
  BOOST_CHECK_NO_THROW(c.check_all_used());  // a default that was read is a known key
  const Config resolved = Config::from_string(c.to_yaml());
  BOOST_TEST(resolved.get<int>("x.y") == 7);
  BOOST_TEST(resolved.get<int>("a") == 1);
}

BOOST_AUTO_TEST_CASE(bad_values_and_files_are_config_errors) {
  Config c = Config::from_string("n: abc\n");
  BOOST_CHECK_THROW(c.get<int>("n"), ConfigError);
  BOOST_CHECK_THROW(c.get<int>("missing"), ConfigError);
  BOOST_CHECK_THROW(Config::from_string("a: [1, 2"), ConfigError);
  BOOST_CHECK_THROW(Config::from_string("- 1\n- 2\n"), ConfigError);  // not a mapping
  BOOST_CHECK_THROW(Config::from_file("/nonexistent/vc3d.yaml"), ConfigError);
}

// fuzz_config's first finding: a flow map with a sequence as a key made check_all_used() throw
// YAML::TypedBadConversion instead of ConfigError (tests/fuzz/regressions/config_nonscalar_key.yaml).
BOOST_AUTO_TEST_CASE(fuzz_regression_non_scalar_key_is_a_config_error) {
  Config c = Config::from_string("base: &b {x: 1, y: 1,[ 2]}\nother: \xd1" "b\n");
  c.get<int>("base.x", 0);
  BOOST_CHECK_THROW(c.check_all_used(), ConfigError);
  Config d = Config::from_string("? [1, 2]\n: 3\n");
  BOOST_CHECK_THROW(d.check_all_used(), ConfigError);
}

BOOST_AUTO_TEST_SUITE_END()
