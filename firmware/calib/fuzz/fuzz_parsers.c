/* libFuzzer harness for the two text parsers of this module pair: the calibration file
 * (husp_calib_parse), a motion-stream line (husp_motion_parse_line) and the whole
 * motion-stream reader (through a pipe), fed the same input. Run: firmware/calib/fuzz/run.sh SECONDS (clang, ASan + UBSan). Whatever the
 * input: no crash, no out-of-bounds access, and an accepted calibration is re-formatted
 * and re-parsed to the same values. */
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <unistd.h>

#include "calib/husp_calib.h"
#include "drivers/husp_motion_stream.h"

static void parse_and_check(const char *text, size_t size)
{
    HuspCalibration cal, again;
    char err[256];
    husp_calib_identity(&cal);
    if (husp_calib_parse(text, size, &cal, err, sizeof err) == 0) {
        char buf[HUSP_CALIB_FILE_MAX];
        int n = husp_calib_format(&cal, buf, sizeof buf);
        if (n < 0 || husp_calib_parse(buf, (size_t)n, &again, err, sizeof err) != 0 ||
            memcmp(&cal, &again, sizeof cal) != 0)
            __builtin_trap();
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char err[256];
    parse_and_check((const char *)data, size);
    /* Again with a correct crc32 line appended, so that the key/value parser behind the
     * checksum gets fuzzed too. */
    static char fixed[HUSP_CALIB_FILE_MAX + 64];
    if (size <= HUSP_CALIB_FILE_MAX) {
        memcpy(fixed, data, size);
        size_t n = size;
        if (n && fixed[n - 1] != '\n') fixed[n++] = '\n';
        uint32_t crc = husp_crc32(fixed, n);
        static const char hex[] = "0123456789abcdef";
        memcpy(fixed + n, "crc32 = 0x", 10);
        n += 10;
        for (int k = 7; k >= 0; k--) fixed[n++] = hex[(crc >> (4 * k)) & 0xF];
        fixed[n++] = '\n';
        parse_and_check(fixed, n);
    }
    char line[HUSP_MOTION_LINE_MAX];
    size_t n = size < sizeof line - 1 ? size : sizeof line - 1;
    memcpy(line, data, n);
    line[n] = '\0';
    HuspMotionRecord rec;
    (void)husp_motion_parse_line(line, &rec, err, sizeof err);
    /* The whole stream reader, through a pipe (inputs are far below the pipe's 64 KiB). */
    int p[2];
    if (pipe(p) == 0) {
        if (write(p[1], data, size) != (ssize_t)size) __builtin_trap();
        close(p[1]);
        static HuspMotionStream ms;
        husp_motion_stream_open_fd(&ms, p[0], true);
        int r, guard = 0;
        /* AGAIN: the per-call read budget was used on lines without a record. */
        while ((r = husp_motion_stream_next(&ms, &rec)) == HUSP_MS_RECORD || r == HUSP_MS_AGAIN)
            if (++guard > (int)size + 1) __builtin_trap(); /* more calls than bytes */
        if (r != HUSP_MS_EOF && r != HUSP_MS_ERROR) __builtin_trap();
        husp_motion_stream_close(&ms);
    }
    return 0;
}
