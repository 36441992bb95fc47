/* Monolithic one-step Q-learning on a tabular world, as a bare C loop: the floor that
 * benchmarks/engine.py compares rltops' engines with.
 *
 *     cc -O2 -o qloop qloop.c
 *     ./qloop WORLD.txt TRIALS RUNS SEED [EPSILON BETA GAMMA CAP]
 *
 * WORLD.txt (whitespace-separated integers, written by benchmarks/engine.py):
 *     n_states n_actions
 *     next[s * n_actions + a]        n_states * n_actions successors
 *     goal[s]                        n_states flags, 1 where the goal holds
 *     n_starts start[0] ... start[n_starts - 1]
 *
 * Each run starts from a zero table, seeded with SEED + run (splitmix64 into
 * xoshiro256**).  Each trial starts from a uniformly drawn start state and ends
 * on reaching a goal state (reward +1, terminal) or after CAP steps.  Action
 * choice is rltops' QModule.act: one uniform u per step; u < epsilon explores
 * with action floor(u * n_actions / epsilon), otherwise (u - epsilon) / (1 - epsilon)
 * breaks ties among the greedy actions.  Update: Q[s,a] += beta (r + gamma max Q[s'] - Q[s,a]),
 * with no bootstrap at the goal.
 *
 * Prints one line per run, "run R STEPS SECONDS", then "total STEPS SECONDS CHECKSUM".
 */
#define _POSIX_C_SOURCE 199309L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static uint64_t rng_s[4];

static uint64_t splitmix64(uint64_t *x) {
    uint64_t z = (*x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

static inline uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

static inline uint64_t xoshiro256ss(void) {
    uint64_t result = rotl(rng_s[1] * 5, 7) * 9;
    uint64_t t = rng_s[1] << 17;
    rng_s[2] ^= rng_s[0];
    rng_s[3] ^= rng_s[1];
    rng_s[1] ^= rng_s[2];
    rng_s[0] ^= rng_s[3];
    rng_s[2] ^= t;
    rng_s[3] = rotl(rng_s[3], 45);
    return result;
}

static inline double uniform(void) { return (double)(xoshiro256ss() >> 11) * 0x1.0p-53; }

static void seed_rng(uint64_t seed) {
    for (int i = 0; i < 4; i++) rng_s[i] = splitmix64(&seed);
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int *read_ints(FILE *f, long n, const char *what) {
    int *v = malloc((size_t)(n > 0 ? n : 1) * sizeof(int));
    if (!v) {
        fprintf(stderr, "qloop: out of memory for %s\n", what);
        exit(2);
    }
    for (long i = 0; i < n; i++) {
        if (fscanf(f, "%d", &v[i]) != 1) {
            fprintf(stderr, "qloop: world file ends inside %s\n", what);
            exit(2);
        }
    }
    return v;
}

int main(int argc, char **argv) {
    if (argc < 5) {
        fprintf(stderr, "usage: %s WORLD TRIALS RUNS SEED [EPSILON BETA GAMMA CAP]\n", argv[0]);
        return 2;
    }
    long trials = atol(argv[2]), runs = atol(argv[3]);
    uint64_t seed = strtoull(argv[4], NULL, 10);
    double eps = argc > 5 ? atof(argv[5]) : 0.1;
    double beta = argc > 6 ? atof(argv[6]) : 0.1;
    double gamma = argc > 7 ? atof(argv[7]) : 0.9;
    long cap = argc > 8 ? atol(argv[8]) : 20000;

    FILE *f = fopen(argv[1], "r");
    if (!f) {
        perror(argv[1]);
        return 2;
    }
    int n, na, n_starts;
    if (fscanf(f, "%d %d", &n, &na) != 2 || n < 1 || na < 1) {
        fprintf(stderr, "qloop: bad header in %s\n", argv[1]);
        return 2;
    }
    int *next = read_ints(f, (long)n * na, "the successor table");
    int *goal = read_ints(f, n, "the goal mask");
    if (fscanf(f, "%d", &n_starts) != 1 || n_starts < 1) {
        fprintf(stderr, "qloop: bad start-state count in %s\n", argv[1]);
        return 2;
    }
    int *starts = read_ints(f, n_starts, "the start states");
    fclose(f);

    double *q = malloc((size_t)n * na * sizeof(double));
    if (!q) return 2;
    const double scale = na / eps, inv = 1.0 / (1.0 - eps);
    long long total = 0;
    double total_secs = 0.0, checksum = 0.0;

    for (long run = 0; run < runs; run++) {
        memset(q, 0, (size_t)n * na * sizeof(double));
        seed_rng(seed + (uint64_t)run);
        long long steps = 0;
        double t0 = now();
        for (long trial = 0; trial < trials; trial++) {
            int s = starts[(int)(uniform() * n_starts)];
            for (long k = 0; k < cap; k++) {
                double u = uniform();
                double *row = q + (long)s * na;
                int a;
                if (u < eps) {
                    a = (int)(u * scale);
                    if (a >= na) a = na - 1;
                } else {
                    double m = row[0];
                    int c = 1;
                    a = 0;
                    for (int j = 1; j < na; j++) {
                        if (row[j] > m) {
                            m = row[j];
                            c = 1;
                            a = j;
                        } else if (row[j] == m) {
                            c++;
                        }
                    }
                    if (c > 1) {
                        int i = (int)((u - eps) * inv * c);
                        if (i >= c) i = c - 1;
                        for (int j = 0; j < na; j++) {
                            if (row[j] == m && i-- == 0) {
                                a = j;
                                break;
                            }
                        }
                    }
                }
                int s2 = next[(long)s * na + a];
                steps++;
                if (goal[s2]) {
                    row[a] += beta * (1.0 - row[a]);
                    break;
                }
                const double *row2 = q + (long)s2 * na;
                double m2 = row2[0];
                for (int j = 1; j < na; j++)
                    if (row2[j] > m2) m2 = row2[j];
                row[a] += beta * (gamma * m2 - row[a]);
                s = s2;
            }
        }
        double secs = now() - t0;
        for (long i = 0; i < (long)n * na; i++) checksum += q[i];
        printf("run %ld %lld %.9f\n", run, steps, secs);
        total += steps;
        total_secs += secs;
    }
    printf("total %lld %.9f %.6f\n", total, total_secs, checksum);
    free(q);
    free(next);
    free(goal);
    free(starts);
    return 0;
}
