// libsvm prints its training progress to stdout unless told otherwise; both of the library's
// libsvm users (SvmModel, the state classifiers) silence it once. Internal; not installed.
#pragma once

#include <mutex>

#include <libsvm/svm.h>

namespace slface {
namespace detail {

inline void quiet_libsvm() {
    static std::once_flag once;
    std::call_once(once, [] { svm_set_print_string_function([](const char*) {}); });
}

}  // namespace detail
}  // namespace slface
