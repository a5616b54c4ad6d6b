/* Reference-side publisher for scripts/bench_bus.sh, built against the liblcm shipped in the
 * PyPI lcm wheel. Publishes N_SMALL messages of SMALL_SIZE bytes on BENCH_SMALL at SMALL_HZ and,
 * interleaved, N_LARGE messages of LARGE_SIZE bytes on BENCH_LARGE at LARGE_HZ. Each payload
 * starts with u64 seq and i64 send time (wall clock, microseconds), big-endian.
 *
 * usage: lcm_bench_pub URL N_SMALL SMALL_HZ N_LARGE LARGE_HZ [SMALL_SIZE LARGE_SIZE]
 */
#include <lcm/lcm.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static int64_t now_ns(clockid_t clk)
{
    struct timespec ts;
    clock_gettime(clk, &ts);
    return (int64_t) ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static void put_be64(uint8_t *p, uint64_t v)
{
    for (int i = 7; i >= 0; i--) {
        p[i] = (uint8_t) (v & 0xff);
        v >>= 8;
    }
}

static void wait_until(int64_t due_ns)
{
    for (;;) {
        int64_t left = due_ns - now_ns(CLOCK_MONOTONIC);
        if (left <= 0)
            return;
        if (left > 200000) {
            struct timespec ts = {0, left - 100000};
            nanosleep(&ts, NULL);
        }
    }
}

int main(int argc, char **argv)
{
    if (argc < 6) {
        fprintf(stderr, "usage: %s URL N_SMALL SMALL_HZ N_LARGE LARGE_HZ [SMALL_SIZE LARGE_SIZE]\n",
                argv[0]);
        return 2;
    }
    const char *url = argv[1];
    long n_small = atol(argv[2]), n_large = atol(argv[4]);
    double small_hz = atof(argv[3]), large_hz = atof(argv[5]);
    size_t small_size = argc > 6 ? (size_t) atol(argv[6]) : 200;
    size_t large_size = argc > 7 ? (size_t) atol(argv[7]) : 1 << 20;
    if (small_size < 16 || large_size < 16 || small_hz <= 0 || large_hz <= 0) {
        fprintf(stderr, "sizes must be >= 16 and rates > 0\n");
        return 2;
    }
    lcm_t *lcm = lcm_create(url[0] ? url : NULL);
    if (!lcm) {
        fprintf(stderr, "lcm_create failed\n");
        return 1;
    }
    uint8_t *small = calloc(1, small_size), *large = calloc(1, large_size);
    int64_t start = now_ns(CLOCK_MONOTONIC);
    long i_small = 0, i_large = 0, failures = 0;
    while (i_small < n_small || i_large < n_large) {
        int64_t due_small = i_small < n_small ? start + (int64_t) (i_small * 1e9 / small_hz) : INT64_MAX;
        int64_t due_large = i_large < n_large ? start + (int64_t) (i_large * 1e9 / large_hz) : INT64_MAX;
        int is_small = due_small <= due_large;
        wait_until(is_small ? due_small : due_large);
        uint8_t *buf = is_small ? small : large;
        long seq = is_small ? i_small++ : i_large++;
        put_be64(buf, (uint64_t) seq);
        put_be64(buf + 8, (uint64_t) (now_ns(CLOCK_REALTIME) / 1000));
        if (lcm_publish(lcm, is_small ? "BENCH_SMALL" : "BENCH_LARGE", buf,
                        (unsigned int) (is_small ? small_size : large_size)) != 0)
            failures++;
    }
    double secs = (now_ns(CLOCK_MONOTONIC) - start) / 1e9;
    fprintf(stderr, "published %ld small + %ld large in %.2f s (%ld publish errors)\n", n_small,
            n_large, secs, failures);
    lcm_destroy(lcm);
    free(small);
    free(large);
    return failures ? 1 : 0;
}
