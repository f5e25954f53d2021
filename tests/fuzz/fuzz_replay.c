/*
 * fuzz_replay.c: main() for the gcc build of a fuzz target: feeds every file
 * given (or every file of every directory given) to LLVMFuzzerTestOneInput
 * once, as libFuzzer does when replaying a corpus. A crash or sanitizer
 * report fails the run. Exit 0 after all inputs, 2 on a usage error.
 */
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int run_file(const char *path)
{
  FILE *f = fopen(path, "rb");
  if (!f) {
    perror(path);
    return -1;
  }
  static uint8_t buf[1 << 20];
  const size_t n = fread(buf, 1, sizeof buf, f);
  fclose(f);
  /* a copy of exactly n bytes, so that an overread shows under ASan */
  uint8_t *copy = malloc(n ? n : 1);
  if (!copy)
    return -1;
  memcpy(copy, buf, n);
  LLVMFuzzerTestOneInput(copy, n);
  free(copy);
  return 0;
}

int main(int argc, char **argv)
{
  if (argc < 2) {
    fprintf(stderr, "usage: %s CORPUS_DIR_OR_FILE...\n", argv[0]);
    return 2;
  }
  long inputs = 0;
  for (int i = 1; i < argc; i++) {
    struct stat st;
    if (stat(argv[i], &st) != 0) {
      perror(argv[i]);
      return 2;
    }
    if (!S_ISDIR(st.st_mode)) {
      inputs += run_file(argv[i]) == 0;
      continue;
    }
    DIR *dir = opendir(argv[i]);
    if (!dir) {
      perror(argv[i]);
      return 2;
    }
    struct dirent *e;
    while ((e = readdir(dir)) != NULL) {
      if (e->d_name[0] == '.')
        continue;
      char path[4096];
      snprintf(path, sizeof path, "%s/%s", argv[i], e->d_name);
      inputs += run_file(path) == 0;
    }
    closedir(dir);
  }
  printf("%s: %ld inputs, no crash\n", argv[0], inputs);
  return inputs > 0 ? 0 : 2;
}
