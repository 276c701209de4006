/* Part of test_capi_v1: fails the build unless <slface/slface.h> is the frozen first header. */
#include <slface/slface.h>

#if defined(SLFACE_FEATURE_COUNT) || defined(SLFACE_ANALYZER_OPTIONS2_VERSION)
#error "test_capi_v1 must be compiled against tests/capi_v1/slface/slface.h, not the current header"
#endif
#if SLFACE_ANALYZER_OPTIONS_VERSION != 1 || SLFACE_EAF_OPTIONS_VERSION != 1
#error "the frozen header's option versions are 1"
#endif

/* ISO C wants a declaration in every translation unit. */
int slface_check_v1_header(void);
int slface_check_v1_header(void) { return SLFACE_ANALYZER_OPTIONS_VERSION; }
