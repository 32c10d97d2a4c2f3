// How a C++ exception crosses a bridge function declared `-> Result<T>`
// (included first by both bridge headers, so cxx's generated code uses it).
//
// cxx's default catches `std::exception` only; anything else thrown would
// reach cxx's `noexcept` shim and call std::terminate. This one turns every
// exception into the Rust-side `Err`, with what() where there is one.
#pragma once

#include <exception>

namespace rust {
namespace behavior {

template <typename Try, typename Fail>
static void trycatch(Try&& func, Fail&& fail) noexcept try {
  func();
} catch (const std::exception& e) {
  fail(e.what());
} catch (...) {
  fail("unknown C++ exception (not a std::exception)");
}

}  // namespace behavior
}  // namespace rust
