#pragma once

#include <sstream>
#include <string>

namespace semmap::internal {

/// Collects the message of a failed check and aborts in its destructor.
/// Only for programmer errors: nothing derived from request data or files
/// may reach a check (return a Status instead).
class CheckFailure {
 public:
  CheckFailure(const char* file, int line, const char* condition);
  [[noreturn]] ~CheckFailure();
  template <typename T>
  CheckFailure& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }

 private:
  std::ostringstream stream_;
};

/// Swallows the stream expression when the check passes.
struct CheckVoidify {
  void operator&(const CheckFailure&) {}
};

using CheckHandler = void (*)(const std::string& message);
/// Replaces the function called before abort (default: spdlog critical).
/// Tests use it to capture messages. Not thread safe; set it at start-up.
void setCheckHandler(CheckHandler handler);

}  // namespace semmap::internal

#define SEMMAP_CHECK(cond)                      \
  (cond) ? (void)0                              \
         : ::semmap::internal::CheckVoidify() & \
               ::semmap::internal::CheckFailure(__FILE__, __LINE__, #cond)

#ifdef NDEBUG
#define SEMMAP_DCHECK(cond)                   \
  true ? (void)0                              \
       : ::semmap::internal::CheckVoidify() & \
             ::semmap::internal::CheckFailure(__FILE__, __LINE__, #cond)
#else
#define SEMMAP_DCHECK(cond) SEMMAP_CHECK(cond)
#endif
