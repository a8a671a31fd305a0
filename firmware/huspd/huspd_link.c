#define _DEFAULT_SOURCE /* cfmakeraw, posix_openpt, ptsname */
#define _XOPEN_SOURCE 600
#include "huspd/huspd_link.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "huspd/huspd_clock.h"

static const struct { int baud; speed_t constant; } bauds[] = {
    {9600, B9600},     {19200, B19200},     {38400, B38400},     {57600, B57600},
    {115200, B115200}, {230400, B230400},   {460800, B460800},   {500000, B500000},
    {921600, B921600}, {1000000, B1000000}, {2000000, B2000000}, {3000000, B3000000},
};

unsigned huspd_baud_constant(int baud)
{
    for (size_t i = 0; i < sizeof bauds / sizeof bauds[0]; i++)
        if (bauds[i].baud == baud)
            return (unsigned)bauds[i].constant;
    return 0;
}

int huspd_serial_configure(int fd, int baud, char *err, size_t errlen)
{
    speed_t speed = (speed_t)huspd_baud_constant(baud);
    if (speed == 0) {
        snprintf(err, errlen, "unsupported baud rate %d", baud);
        return -1;
    }
    struct termios t;
    if (tcgetattr(fd, &t) != 0) {
        snprintf(err, errlen, "not a terminal (tcgetattr: %s)", strerror(errno));
        return -1;
    }
    cfmakeraw(&t);                         /* no echo, no canonical mode, no CR/LF mapping */
    t.c_cflag |= CLOCAL | CREAD;           /* ignore modem lines; enable the receiver */
    t.c_cflag &= ~(tcflag_t)(CSTOPB | PARENB | CRTSCTS);
    t.c_iflag &= ~(tcflag_t)(IXON | IXOFF | IXANY); /* 0x11/0x13 are data */
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    if (cfsetispeed(&t, speed) != 0 || cfsetospeed(&t, speed) != 0 ||
        tcsetattr(fd, TCSANOW, &t) != 0) {
        snprintf(err, errlen, "cannot set raw mode at %d baud: %s", baud, strerror(errno));
        return -1;
    }
    return 0;
}

static void link_reset(HuspdLink *l, HuspdLinkKind kind)
{
    memset(l, 0, sizeof *l);
    l->kind = kind;
    l->fd = -1;
    l->slave_fd = -1;
}

int huspd_link_open_serial(HuspdLink *l, const char *path, int baud, char *err, size_t errlen)
{
    link_reset(l, HUSPD_LINK_SERIAL);
    snprintf(l->path, sizeof l->path, "%s", path);
    l->baud = baud;
    l->fd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (l->fd < 0) {
        snprintf(err, errlen, "cannot open %s: %s", path, strerror(errno));
        return -1;
    }
    if (huspd_serial_configure(l->fd, baud, err, errlen) != 0) {
        close(l->fd);
        l->fd = -1;
        return -1;
    }
    tcflush(l->fd, TCIOFLUSH);
    l->readable = true;
    return 0;
}

static const char *file_kind(mode_t m)
{
    return S_ISREG(m) ? "a regular file" : S_ISDIR(m) ? "a directory" : S_ISFIFO(m) ? "a FIFO"
         : S_ISCHR(m) ? "a character device" : S_ISBLK(m) ? "a block device"
         : S_ISSOCK(m) ? "a socket" : "a special file";
}

/* Is path a symbolic link to a pseudo-terminal (/dev/pts/N)? Its target, if so. */
static bool is_pty_link(const char *path, char *target, size_t cap)
{
    ssize_t n = readlink(path, target, cap - 1);
    if (n < 0)
        return false;
    target[n] = '\0';
    return strncmp(target, "/dev/pts/", 9) == 0;
}

/* Make path a symbolic link to the pty. Only a link to a pty (a stale one from an earlier
 * run) is replaced; a file, a directory, anything else, or a link elsewhere is refused:
 * --pty-link must never destroy data. The new link is made under a temporary name beside
 * path and renamed over the old one (atomic: a host never sees path missing). */
static int make_pty_link(const char *path, const char *pty, char *err, size_t errlen)
{
    struct stat st;
    char old[256];
    bool replace = false;
    if (lstat(path, &st) == 0) {
        if (!S_ISLNK(st.st_mode)) {
            snprintf(err, errlen, "--pty-link %s: exists and is %s, not a link: not replaced",
                     path, file_kind(st.st_mode));
            return -1;
        }
        if (!is_pty_link(path, old, sizeof old)) {
            snprintf(err, errlen,
                     "--pty-link %s: a symbolic link to %s, not to a pseudo-terminal: "
                     "not replaced", path, old);
            return -1;
        }
        replace = true;
    } else if (errno != ENOENT) {
        snprintf(err, errlen, "--pty-link %s: %s", path, strerror(errno));
        return -1;
    }
    if (!replace) {
        /* Nothing there: symlink() itself refuses (EEXIST) if something appeared since. */
        if (symlink(pty, path) != 0) {
            snprintf(err, errlen, "cannot link %s -> %s: %s", path, pty, strerror(errno));
            return -1;
        }
        return 0;
    }
    char tmp[300];
    if ((size_t)snprintf(tmp, sizeof tmp, "%s.huspd-%ld", path, (long)getpid()) >= sizeof tmp) {
        snprintf(err, errlen, "--pty-link %s: path too long", path);
        return -1;
    }
    if (symlink(pty, tmp) != 0) {
        snprintf(err, errlen, "cannot link %s -> %s: %s", tmp, pty, strerror(errno));
        return -1;
    }
    if (rename(tmp, path) != 0) {
        snprintf(err, errlen, "cannot rename %s to %s: %s", tmp, path, strerror(errno));
        unlink(tmp);
        return -1;
    }
    return 0;
}

int huspd_link_open_pty(HuspdLink *l, const char *symlink_path, char *err, size_t errlen)
{
    link_reset(l, HUSPD_LINK_PTY);
    l->fd = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (l->fd < 0 || grantpt(l->fd) != 0 || unlockpt(l->fd) != 0 || !ptsname(l->fd)) {
        snprintf(err, errlen, "cannot create a pseudo-terminal: %s", strerror(errno));
        if (l->fd >= 0)
            close(l->fd);
        l->fd = -1;
        return -1;
    }
    snprintf(l->path, sizeof l->path, "%s", ptsname(l->fd));
    /* Hold the slave open ourselves: the pty then survives hosts connecting and leaving,
     * and its termios (raw: binary frames must pass unchanged) stays as set here. */
    l->slave_fd = open(l->path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (l->slave_fd < 0 || huspd_serial_configure(l->slave_fd, 115200, err, errlen) != 0) {
        if (l->slave_fd < 0)
            snprintf(err, errlen, "cannot open %s: %s", l->path, strerror(errno));
        huspd_link_close(l);
        return -1;
    }
    if (symlink_path && *symlink_path) {
        if (make_pty_link(symlink_path, l->path, err, errlen) != 0) {
            huspd_link_close(l);
            return -1;
        }
        snprintf(l->symlink_path, sizeof l->symlink_path, "%s", symlink_path);
    }
    l->readable = true;
    return 0;
}

int huspd_link_open_stdout(HuspdLink *l)
{
    link_reset(l, HUSPD_LINK_STDOUT);
    snprintf(l->path, sizeof l->path, "(stdout)");
    l->fd = STDOUT_FILENO;
    int flags = fcntl(l->fd, F_GETFL);
    if (flags >= 0)
        fcntl(l->fd, F_SETFL, flags | O_NONBLOCK);
    return 0;
}

int huspd_link_open_file(HuspdLink *l, const char *path, char *err, size_t errlen)
{
    link_reset(l, HUSPD_LINK_FILE);
    snprintf(l->path, sizeof l->path, "%s", path);
    l->fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_NONBLOCK | O_CLOEXEC, 0644);
    if (l->fd < 0) {
        snprintf(err, errlen, "cannot open %s for writing: %s", path, strerror(errno));
        return -1;
    }
    return 0;
}

void huspd_link_flush(HuspdLink *l)
{
    while (l->fd >= 0 && l->tx_len > 0) {
        ssize_t w = write(l->fd, l->tx, l->tx_len);
        if (w > 0) {
            memmove(l->tx, l->tx + w, l->tx_len - (size_t)w);
            l->tx_len -= (size_t)w;
            continue;
        }
        if (w < 0 && errno == EINTR)
            continue;
        if (w < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
            l->write_errors++;
            if (errno == EPIPE && l->kind != HUSPD_LINK_SERIAL)
                l->lost = true;
            if (l->kind == HUSPD_LINK_SERIAL) { /* unplugged: reopen later */
                close(l->fd);
                l->fd = -1;
            }
            l->tx_len = 0;
        }
        return;
    }
}

bool huspd_link_send(HuspdLink *l, const uint8_t *frame, size_t n)
{
    huspd_link_flush(l);
    if (l->fd < 0 || n > sizeof l->tx - l->tx_len) {
        l->tx_dropped++;
        return false;
    }
    memcpy(l->tx + l->tx_len, frame, n);
    l->tx_len += n;
    l->frames_sent++;
    huspd_link_flush(l);
    return true;
}

void huspd_link_drain(HuspdLink *l, int timeout_ms)
{
    int64_t end = huspd_monotonic_ns() + (int64_t)timeout_ms * 1000000LL;
    while (l->fd >= 0 && l->tx_len > 0 && !l->lost) {
        int64_t left_ms = (end - huspd_monotonic_ns()) / 1000000LL;
        if (left_ms <= 0)
            break;
        struct pollfd p = {.fd = l->fd, .events = POLLOUT};
        if (poll(&p, 1, (int)left_ms) <= 0 || (p.revents & (POLLERR | POLLNVAL)))
            break;
        huspd_link_flush(l);
    }
    if (l->fd >= 0 && l->kind == HUSPD_LINK_SERIAL)
        tcdrain(l->fd);
    /* pty: closing the master hangs the slave up and its unread input is lost, so give a
     * connected host the rest of the time to read what is queued (FIONREAD on our own
     * slave handle: bytes not yet read). */
    for (int k = 0; l->kind == HUSPD_LINK_PTY && l->slave_fd >= 0 && huspd_monotonic_ns() < end; k++) {
        int queued = 0;
        /* The kernel moves written bytes to the slave's queue asynchronously: look only
         * after a few ms. */
        if (k == 0) {
            struct timespec first = {0, 20000000};
            nanosleep(&first, NULL);
        }
        if (ioctl(l->slave_fd, FIONREAD, &queued) != 0 || queued == 0)
            break;
        struct timespec ts = {0, 5000000};
        nanosleep(&ts, NULL);
    }
}

size_t huspd_link_read(HuspdLink *l, uint8_t *buf, size_t cap)
{
    if (!l->readable || l->fd < 0)
        return 0;
    ssize_t r = read(l->fd, buf, cap);
    return r > 0 ? (size_t)r : 0;
}

bool huspd_link_reopen(HuspdLink *l, char *err, size_t errlen)
{
    if (l->kind != HUSPD_LINK_SERIAL || l->fd >= 0)
        return l->fd >= 0;
    HuspdLink fresh;
    if (huspd_link_open_serial(&fresh, l->path, l->baud, err, errlen) != 0)
        return false;
    l->fd = fresh.fd;
    return true;
}

void huspd_link_close(HuspdLink *l)
{
    if (l->fd >= 0 && l->kind != HUSPD_LINK_STDOUT)
        close(l->fd);
    if (l->slave_fd >= 0)
        close(l->slave_fd);
    char target[256];
    /* Only our own link: whatever replaced it meanwhile is not ours to delete. */
    if (l->symlink_path[0] && is_pty_link(l->symlink_path, target, sizeof target) &&
        strcmp(target, l->path) == 0)
        unlink(l->symlink_path);
    l->fd = -1;
    l->slave_fd = -1;
    l->symlink_path[0] = 0;
}
