/* A raw protocol client for nspawn_test.sh (the container has no socat or
 * python): connects to imufused's socket, prints the greeting line, then sends
 * each LINE given and prints the one line that answers it.
 *
 *     nspawn_client SOCKET [LINE ...]
 *
 * Every line printed is what the server sent, without its newline; "EOF" when
 * the server closed the connection, "TIMEOUT" when nothing came within 5 s
 * (and the client stops there). Exit status: 0 when every line was answered,
 * 1 otherwise, 2 when it could not connect. */
#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

static char buf[65536];
static size_t have;

/* Reads one line into line (NUL-terminated, newline dropped): 1 on a line,
 * 0 on EOF, -1 on a timeout or an error. */
static int read_line(int fd, char *line, size_t size) {
  for (;;) {
    char *nl = memchr(buf, '\n', have);
    if (nl) {
      size_t n = (size_t)(nl - buf);
      size_t copy = n < size - 1 ? n : size - 1;
      memcpy(line, buf, copy);
      line[copy] = '\0';
      memmove(buf, nl + 1, have - n - 1);
      have -= n + 1;
      return 1;
    }
    if (have == sizeof buf) return -1; /* a line longer than the protocol allows */
    struct pollfd p = {.fd = fd, .events = POLLIN};
    int r = poll(&p, 1, 5000);
    if (r <= 0) return -1;
    ssize_t got = read(fd, buf + have, sizeof buf - have);
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) return -1;
    if (got == 0) return 0;
    have += (size_t)got;
  }
}

/* Prints the next line, or EOF / TIMEOUT; returns 1 when it was a line. */
static int print_reply(int fd) {
  static char line[65536];
  int r = read_line(fd, line, sizeof line);
  puts(r > 0 ? line : r == 0 ? "EOF" : "TIMEOUT");
  fflush(stdout);
  return r > 0;
}

int main(int argc, char **argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: %s SOCKET [LINE ...]\n", argv[0]);
    return 2;
  }
  struct sockaddr_un addr = {.sun_family = AF_UNIX};
  if (strlen(argv[1]) >= sizeof addr.sun_path) {
    fprintf(stderr, "%s: socket path too long\n", argv[0]);
    return 2;
  }
  strcpy(addr.sun_path, argv[1]);
  int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0 || connect(fd, (struct sockaddr *)&addr, sizeof addr) != 0) {
    fprintf(stderr, "%s: connect %s: %s\n", argv[0], argv[1], strerror(errno));
    return 2;
  }
  if (!print_reply(fd)) return 1;
  for (int i = 2; i < argc; ++i) {
    size_t n = strlen(argv[i]);
    if (write(fd, argv[i], n) != (ssize_t)n || write(fd, "\n", 1) != 1) {
      puts("EOF");
      return 1;
    }
    if (!print_reply(fd)) return 1;
  }
  close(fd);
  return 0;
}
