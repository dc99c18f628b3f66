// Preloaded by check_label.sh: every way a test could start a thread or a
// process ends it with exit 99 and names the call, as qemu-user 7.2 cannot
// run them (cmake/needs-threads.cmake).
#define _GNU_SOURCE
#include <pthread.h>
#include <spawn.h>
#include <stdio.h>
#include <unistd.h>

enum { kNeedsThreadsExit = 99 };

static void refuse(const char* call) {
  fprintf(stderr, "\nneeds_threads: %s called\n", call);
  fflush(stderr);
  _exit(kNeedsThreadsExit);
}

int pthread_create(pthread_t* thread, const pthread_attr_t* attr, void* (*start)(void*), void* arg) {
  (void)thread, (void)attr, (void)start, (void)arg;
  refuse("pthread_create");
  return -1;
}
pid_t fork(void) {
  refuse("fork");
  return -1;
}
pid_t vfork(void) {
  refuse("vfork");
  return -1;
}
int system(const char* command) {
  (void)command;
  refuse("system");
  return -1;
}
FILE* popen(const char* command, const char* mode) {
  (void)command, (void)mode;
  refuse("popen");
  return NULL;
}
int posix_spawn(pid_t* pid, const char* path, const posix_spawn_file_actions_t* actions,
                const posix_spawnattr_t* attr, char* const argv[], char* const envp[]) {
  (void)pid, (void)path, (void)actions, (void)attr, (void)argv, (void)envp;
  refuse("posix_spawn");
  return -1;
}
int posix_spawnp(pid_t* pid, const char* file, const posix_spawn_file_actions_t* actions,
                 const posix_spawnattr_t* attr, char* const argv[], char* const envp[]) {
  (void)pid, (void)file, (void)actions, (void)attr, (void)argv, (void)envp;
  refuse("posix_spawnp");
  return -1;
}
