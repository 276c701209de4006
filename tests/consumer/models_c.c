/* The C ABI's model lookup in an installed tree: makes an analyzer with the default models.
 *   models_c             must succeed (prints "analyzer created")
 *   models_c TEXT        must fail with SLFACE_E_MODEL and a message containing TEXT
 * Built and run by run_relocation_test.cmake against the relocated install (pkg-config). */
#include <stdio.h>
#include <string.h>

#include <slface/slface.h>

int main(int argc, char **argv) {
    slface_analyzer *analyzer = NULL;
    const int status = slface_analyzer_create(&analyzer, NULL);
    if (argc < 2) {
        if (status != SLFACE_OK) {
            fprintf(stderr, "slface_analyzer_create: %s: %s\n", slface_status_name(status), slface_last_error());
            return 1;
        }
        slface_analyzer_destroy(analyzer);
        printf("analyzer created\n");
        return 0;
    }
    if (status != SLFACE_E_MODEL || strstr(slface_last_error(), argv[1]) == NULL) {
        fprintf(stderr, "expected SLFACE_E_MODEL naming '%s', got %s: %s\n", argv[1], slface_status_name(status),
                slface_last_error());
        slface_analyzer_destroy(analyzer);
        return 1;
    }
    printf("refused: %s\n", slface_last_error());
    return 0;
}
