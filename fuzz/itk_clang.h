#pragma once
// Force-included (-include) into src/io/image_io_itk.cpp in the fuzz build only.
// Debian's ITK 5.2 headers know only the compiler ITK was built with: under clang,
// itk_compiler_detection.h stops with "Unsupported compiler". The fuzz build compiles that
// unit with clang (for libFuzzer's coverage and the sanitizers), so here the detection is
// run once as for GCC 12, whose language features clang 14 has; the macros are restored after.
#pragma push_macro("__clang__")
#pragma push_macro("__GNUC__")
#pragma push_macro("__GNUC_MINOR__")
#undef __clang__
#undef __GNUC__
#undef __GNUC_MINOR__
#define __GNUC__ 12
#define __GNUC_MINOR__ 2
#include <itk_compiler_detection.h>
#pragma pop_macro("__GNUC_MINOR__")
#pragma pop_macro("__GNUC__")
#pragma pop_macro("__clang__")
