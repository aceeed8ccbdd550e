#pragma once
// Bad input is refused with an InputError whose message is one line naming
// the culprit: expect_input_error(f, {"key", ...}) runs f and checks that.
#include <gtest/gtest.h>

#include <initializer_list>
#include <string>

#include "core/errors.hpp"

namespace statlin::testing {

// Runs `f`, expects an InputError whose message contains every one of `needles`.
template <class F>
void expect_input_error(F f, std::initializer_list<std::string> needles) {
  try {
    f();
    ADD_FAILURE() << "no InputError thrown";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    for (const auto& n : needles) EXPECT_NE(msg.find(n), std::string::npos) << "message: " << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "message is not one line: " << msg;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
  }
}

}  // namespace statlin::testing
