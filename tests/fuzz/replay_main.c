/* A main() for the fuzz harness without libFuzzer: runs LLVMFuzzerTestOneInput once on
 * every file named on the command line (directories: every file in them, sorted), so
 * the seed corpus and the regression inputs replay with any compiler and sanitizer.
 * Exits non-zero when a path cannot be read; a failing input aborts the process. */
#define _POSIX_C_SOURCE 200809L

#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int replay_file(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "cannot open %s\n", path);
        return 1;
    }
    size_t capacity = 4096, size = 0;
    uint8_t *data = malloc(capacity);
    size_t got;
    while (data && (got = fread(data + size, 1, capacity - size, f)) > 0) {
        size += got;
        if (size == capacity) data = realloc(data, capacity *= 2);
    }
    fclose(f);
    if (!data) return 1;
    LLVMFuzzerTestOneInput(data, size);
    free(data);
    return 0;
}

static int compare(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

static int replay(const char *path, long *count) {
    struct stat st;
    if (stat(path, &st) != 0) {
        fprintf(stderr, "cannot read %s\n", path);
        return 1;
    }
    if (!S_ISDIR(st.st_mode)) {
        (*count)++;
        return replay_file(path);
    }
    DIR *dir = opendir(path);
    if (!dir) return 1;
    char **names = NULL;
    size_t n = 0;
    struct dirent *entry;
    while ((entry = readdir(dir)) != NULL) {
        if (entry->d_name[0] == '.') continue;
        names = realloc(names, (n + 1) * sizeof *names);
        names[n] = malloc(strlen(path) + strlen(entry->d_name) + 2);
        sprintf(names[n++], "%s/%s", path, entry->d_name);
    }
    closedir(dir);
    if (n) qsort(names, n, sizeof *names, compare);
    int failures = 0;
    for (size_t k = 0; k < n; k++) {
        failures += replay(names[k], count);
        free(names[k]);
    }
    free(names);
    return failures;
}

int main(int argc, char **argv) {
    long count = 0;
    int failures = 0;
    for (int i = 1; i < argc; i++) failures += replay(argv[i], &count);
    printf("replayed %ld inputs from %d paths%s\n", count, argc - 1, failures ? " (some unreadable)" : "");
    return failures ? 1 : 0;
}
