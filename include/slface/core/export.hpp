// SLFACE_API marks the symbols of the C++ library that are visible outside it.
// Everything else is hidden (the library is built with -fvisibility=hidden).
#pragma once

#if defined(SLFACE_STATIC_DEFINE)
#define SLFACE_API
#elif defined(_WIN32)
#if defined(SLFACE_BUILDING)
#define SLFACE_API __declspec(dllexport)
#else
#define SLFACE_API __declspec(dllimport)
#endif
#else
#define SLFACE_API __attribute__((visibility("default")))
#endif
