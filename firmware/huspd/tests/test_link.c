/* The line to the host on a real pseudo-terminal: termios raw mode (every byte value passes
 * unchanged, no echo), the daemon's own pty, whole-frame drops under back-pressure, and
 * --pty-link replacing only a link to a pty. */
#define _DEFAULT_SOURCE
#define _XOPEN_SOURCE 600
#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include "huspd/huspd_link.h"
#include "tests/husp_test.h"
#include "wire/husp_wire.h"
#include "wire/husp_wire_decoder.h"

static size_t read_all(int fd, uint8_t *buf, size_t cap)
{
    size_t n = 0;
    for (int idle = 0; idle < 50 && n < cap;) {
        ssize_t r = read(fd, buf + n, cap - n);
        if (r > 0) {
            n += (size_t)r;
            idle = 0;
        } else {
            usleep(2000);
            idle++;
        }
    }
    return n;
}

static void test_termios_raw_mode(void)
{
    int master = posix_openpt(O_RDWR | O_NOCTTY);
    HUSP_CHECK(master >= 0 && grantpt(master) == 0 && unlockpt(master) == 0);
    int slave = open(ptsname(master), O_RDWR | O_NOCTTY | O_NONBLOCK);
    HUSP_CHECK(slave >= 0);
    char err[200];
    HUSP_CHECK(huspd_serial_configure(slave, 115200, err, sizeof err) == 0);
    struct termios t;
    HUSP_CHECK(tcgetattr(slave, &t) == 0);
    HUSP_CHECK(!(t.c_lflag & (ICANON | ECHO | ISIG | IEXTEN)));
    HUSP_CHECK(!(t.c_iflag & (ICRNL | INLCR | IGNCR | IXON | IXOFF | ISTRIP)));
    HUSP_CHECK(!(t.c_oflag & OPOST));
    HUSP_CHECK((t.c_cflag & CSIZE) == CS8 && !(t.c_cflag & PARENB) && (t.c_cflag & CLOCAL));
    HUSP_CHECK(cfgetospeed(&t) == B115200 && t.c_cc[VMIN] == 0);
    HUSP_CHECK(huspd_serial_configure(slave, 12345, err, sizeof err) != 0);
    HUSP_CHECK(huspd_serial_configure(STDIN_FILENO + 100, 115200, err, sizeof err) != 0);
    /* Every byte value passes unchanged both ways (CR, LF, XON/XOFF, ^C, 0x00, 0xFF). */
    uint8_t all[256], got[512];
    for (int i = 0; i < 256; i++)
        all[i] = (uint8_t)i;
    HUSP_CHECK(write(master, all, 256) == 256);
    HUSP_CHECK(read_all(slave, got, sizeof got) == 256 && memcmp(got, all, 256) == 0);
    HUSP_CHECK(write(slave, all, 256) == 256);
    int fl = fcntl(master, F_GETFL);
    fcntl(master, F_SETFL, fl | O_NONBLOCK);
    HUSP_CHECK(read_all(master, got, sizeof got) == 256 && memcmp(got, all, 256) == 0);
    close(slave);
    close(master);
}

static size_t attitude_frame(uint16_t seq, uint8_t *out)
{
    HuspWireMessage m = {.type = HUSP_MSG_ATTITUDE, .seq = seq};
    m.u.attitude.t_us = seq * 1000u;
    m.u.attitude.roll = 0.5f;
    return husp_wire_encode(&m, out, HUSP_WIRE_MAX_FRAME);
}

static void test_daemon_pty_and_back_pressure(void)
{
    HuspdLink l;
    char err[300];
    const char *link_path = "test_link_pty";
    HUSP_CHECK(huspd_link_open_pty(&l, link_path, err, sizeof err) == 0);
    HUSP_CHECK(strncmp(l.path, "/dev/pts/", 9) == 0);
    char target[256] = {0};
    HUSP_CHECK(readlink(link_path, target, sizeof target - 1) > 0 && strcmp(target, l.path) == 0);
    int host = open(link_path, O_RDWR | O_NOCTTY | O_NONBLOCK);
    HUSP_CHECK(host >= 0);
    /* Nobody reads for a while: the pty fills, later frames are dropped whole. */
    uint8_t frame[HUSP_WIRE_MAX_FRAME];
    uint16_t sent = 0;
    for (int i = 0; i < 3000; i++) {
        size_t n = attitude_frame((uint16_t)i, frame);
        if (huspd_link_send(&l, frame, n))
            sent++;
    }
    HUSP_CHECK(l.tx_dropped > 0);
    HUSP_CHECK(l.frames_sent == sent && l.frames_sent + l.tx_dropped == 3000);
    /* Drain while the host reads: everything that was accepted arrives as whole frames. */
    static uint8_t buf[1 << 18];
    size_t total = 0;
    for (int k = 0; k < 200 && total < sizeof buf; k++) {
        huspd_link_flush(&l);
        ssize_t r = read(host, buf + total, sizeof buf - total);
        if (r > 0)
            total += (size_t)r;
        else if (l.tx_len == 0)
            break;
        else
            usleep(1000);
    }
    HuspWireDecoder d;
    husp_wire_decoder_init(&d);
    husp_wire_decoder_feed(&d, buf, total, NULL, NULL);
    HUSP_CHECK(d.stats.frames_ok == sent);
    HUSP_CHECK(d.stats.bytes_dropped == 0 && d.stats.crc_errors == 0 && d.stats.cobs_errors == 0);
    /* Host -> probe direction. */
    const uint8_t cmd[] = {1, 2, 3};
    HUSP_CHECK(write(host, cmd, 3) == 3);
    uint8_t in[16];
    size_t n = 0;
    for (int k = 0; k < 100 && n < 3; k++) {
        n += huspd_link_read(&l, in + n, sizeof in - n);
        usleep(1000);
    }
    HUSP_CHECK(n == 3 && memcmp(in, cmd, 3) == 0);
    close(host);
    huspd_link_close(&l);
    HUSP_CHECK(access(link_path, F_OK) != 0); /* symlink removed */
}

static bool file_is(const char *path, const char *content)
{
    char buf[64] = {0};
    int fd = open(path, O_RDONLY);
    if (fd < 0)
        return false;
    ssize_t n = read(fd, buf, sizeof buf - 1);
    close(fd);
    return n == (ssize_t)strlen(content) && strcmp(buf, content) == 0;
}

/* --pty-link never destroys what is at PATH: a regular file, a directory, a FIFO or a link
 * to anything but a pty is refused with a clear error and left as it was; only a stale
 * link to a pty is replaced; at close only our own link is removed. */
static void test_pty_link_replaces_only_a_pty_link(void)
{
    char dir[] = "/tmp/husp_ptylink_XXXXXX";
    HUSP_CHECK(mkdtemp(dir) != NULL);
    char at[128], data[128], sub[128], fifo[128], other[128];
    snprintf(at, sizeof at, "%s/probe", dir);
    snprintf(data, sizeof data, "%s/data.txt", dir);
    snprintf(sub, sizeof sub, "%s/sub", dir);
    snprintf(fifo, sizeof fifo, "%s/fifo", dir);
    snprintf(other, sizeof other, "%s/other", dir);
    HuspdLink l;
    char err[300];
    /* A regular file. */
    int fd = open(at, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    HUSP_CHECK(fd >= 0 && write(fd, "precious", 8) == 8);
    close(fd);
    HUSP_CHECK(huspd_link_open_pty(&l, at, err, sizeof err) != 0);
    HUSP_CHECK(strstr(err, "a regular file") != NULL && strstr(err, "not replaced") != NULL);
    HUSP_CHECK(file_is(at, "precious"));
    HUSP_CHECK(l.fd < 0 && l.slave_fd < 0);
    HUSP_CHECK(rename(at, data) == 0);
    /* A directory, a FIFO. */
    HUSP_CHECK(mkdir(at, 0700) == 0);
    HUSP_CHECK(huspd_link_open_pty(&l, at, err, sizeof err) != 0);
    HUSP_CHECK(strstr(err, "a directory") != NULL);
    HUSP_CHECK(rename(at, sub) == 0);
    HUSP_CHECK(mkfifo(at, 0600) == 0);
    HUSP_CHECK(huspd_link_open_pty(&l, at, err, sizeof err) != 0);
    HUSP_CHECK(strstr(err, "a FIFO") != NULL);
    HUSP_CHECK(rename(at, fifo) == 0);
    /* A link to a regular file: neither the link nor its file is touched. */
    HUSP_CHECK(symlink(data, at) == 0);
    HUSP_CHECK(huspd_link_open_pty(&l, at, err, sizeof err) != 0);
    HUSP_CHECK(strstr(err, "not to a pseudo-terminal") != NULL);
    char target[256] = {0};
    HUSP_CHECK(readlink(at, target, sizeof target - 1) > 0 && strcmp(target, data) == 0);
    HUSP_CHECK(file_is(data, "precious"));
    HUSP_CHECK(unlink(at) == 0);
    /* A stale link to a pty from an earlier run: replaced (renamed over, no temp left). */
    HUSP_CHECK(symlink("/dev/pts/99999", at) == 0);
    HUSP_CHECK(huspd_link_open_pty(&l, at, err, sizeof err) == 0);
    memset(target, 0, sizeof target);
    HUSP_CHECK(readlink(at, target, sizeof target - 1) > 0 && strcmp(target, l.path) == 0);
    char tmp[300];
    snprintf(tmp, sizeof tmp, "%s.huspd-%ld", at, (long)getpid());
    HUSP_CHECK(access(tmp, F_OK) != 0);
    huspd_link_close(&l);
    HUSP_CHECK(access(at, F_OK) != 0 && errno == ENOENT); /* our link, removed */
    /* Replaced by a file while running: not ours any more, not deleted at close. */
    HUSP_CHECK(huspd_link_open_pty(&l, at, err, sizeof err) == 0);
    fd = open(other, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    HUSP_CHECK(fd >= 0 && write(fd, "mine", 4) == 4);
    close(fd);
    HUSP_CHECK(rename(other, at) == 0);
    huspd_link_close(&l);
    HUSP_CHECK(file_is(at, "mine"));
    unlink(at);
    unlink(data);
    unlink(fifo);
    rmdir(sub);
    rmdir(dir);
}

int main(void)
{
    HUSP_RUN(test_termios_raw_mode);
    HUSP_RUN(test_daemon_pty_and_back_pressure);
    HUSP_RUN(test_pty_link_replaces_only_a_pty_link);
    return husp_test_report();
}
