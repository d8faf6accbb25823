/*
 * bench_photonmap: the photon map (compact and full mode) against
 * nanoflann's KDTreeSingleIndexAdaptor and a brute-force scan, on the same
 * photons and the same queries, in the same run, one thread, timed in the
 * thread's CPU time.
 *
 * Two distributions of photons and queries:
 *   light:   80% of the points crowd a light (distance from it ~ u^3, as
 *            photons near an emitter), 20% lie on a floor; queries at
 *            stored photons (jittered by 1e-4).
 *   surface: photons traced in a unit room with two blocks from a square
 *            light in the ceiling (cosine emission, cosine bounces,
 *            Russian roulette at albedo 0.6), one stored at every hit, so
 *            they lie on surfaces as a renderer's do; queries uniformly on
 *            the room's six faces (not under a block).
 * Ball radii are chosen per query so that the ball holds 50 (or 200)
 * photons: halfway between the 50th and the 51st nearest one. A ball
 * query visits every photon in the ball and sums its power (the photon map
 * decodes it; nanoflann's callback reads it from the host's array). k-NN
 * is unbounded (max_r = INFINITY) and is timed twice for the map: with
 * qmc_photonmap_knn_index (indices and squared distances, as nanoflann's
 * knnSearch) and with qmc_photonmap_knn (decoded photons). Every figure is
 * the median of --repeat runs; the contenders take turns within each run,
 * and the ratios are the medians of the per-run ratios. The results of all
 * three are checked to agree.
 *
 *   bench_photonmap [--n N[,N...]] [--dist light|surface|both]
 *                   [--queries Q] [--brute B] [--repeat R]
 *
 * SPDX-License-Identifier: MIT
 */
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include <nanoflann.hpp>

#include <qmcgi/photonmap.h>

namespace {

/* CPU seconds of this thread: time the core spends on other work of a
 * shared machine does not count. */
double now()
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Median over runs of a[r] / b[r]: the ratio of two contenders measured in
 * the same run, so that load changes between runs cancel out. */
double ratio(const std::vector<double> &a, const std::vector<double> &b)
{
    std::vector<double> v;
    for (size_t r = 0; r < a.size() && r < b.size(); r++)
        v.push_back(a[r] / b[r]);
    return median(v);
}

struct Rng {
    uint64_t s;
    uint64_t next()
    {
        uint64_t z = (s += 0x9e3779b97f4a7c15ULL);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
        return z ^ (z >> 31);
    }
    double uniform() { return (double)(next() >> 11) * 0x1.0p-53; }
};

/* The host's photons, as nanoflann's dataset adaptor. */
struct Cloud {
    std::vector<float> xyz, dir, power;
    size_t kdtree_get_point_count() const { return xyz.size() / 3; }
    float kdtree_get_pt(uint32_t i, size_t d) const { return xyz[3 * i + d]; }
    template <class B> bool kdtree_get_bbox(B &) const { return false; }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<
    nanoflann::L2_Simple_Adaptor<float, Cloud, float, uint32_t>, Cloud, 3,
    uint32_t>;

void make_cloud(Cloud &c, size_t n, uint64_t seed)
{
    Rng r{seed};
    c.xyz.resize(3 * n);
    c.dir.resize(3 * n);
    c.power.resize(3 * n);
    for (size_t i = 0; i < n; i++) {
        float *p = &c.xyz[3 * i];
        if (r.uniform() < 0.8) {
            double u = r.uniform(), z = 2.0 * r.uniform() - 1.0;
            double ph = 6.283185307179586 * r.uniform();
            double s = std::sqrt(1.0 - z * z), rad = 0.4 * u * u * u;
            p[0] = (float)(0.5 + rad * s * std::cos(ph));
            p[1] = (float)(0.95 + rad * s * std::sin(ph));
            p[2] = (float)(0.5 + rad * z);
        } else {
            p[0] = (float)r.uniform();
            p[1] = 0.0f;
            p[2] = (float)r.uniform();
        }
        double z = -r.uniform(), ph = 6.283185307179586 * r.uniform();
        double s = std::sqrt(1.0 - z * z);
        c.dir[3 * i] = (float)(s * std::cos(ph));
        c.dir[3 * i + 1] = (float)z;
        c.dir[3 * i + 2] = (float)(s * std::sin(ph));
        for (int k = 0; k < 3; k++)
            c.power[3 * i + k] = (float)(1e-6 * (0.5 + r.uniform()));
    }
}

/* ---- the surface distribution: photons traced in a room -------------- */

/* The unit room [0,1]^3 and two blocks standing on its floor (y = 0). */
struct Box {
    double lo[3], hi[3];
};
const Box ROOM = {{0, 0, 0}, {1, 1, 1}};
const Box BLOCKS[2] = {{{0.15, 0.0, 0.50}, {0.45, 0.60, 0.80}},
                       {{0.55, 0.0, 0.15}, {0.85, 0.30, 0.45}}};

/* Cosine-distributed direction about the unit normal n. */
void cosine_dir(Rng &r, const double n[3], double d[3])
{
    double t[3], b[3];
    if (std::fabs(n[0]) > 0.5) {
        t[0] = n[2], t[1] = 0.0, t[2] = -n[0];
    } else {
        t[0] = 0.0, t[1] = -n[2], t[2] = n[1];
    }
    double l = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    for (int a = 0; a < 3; a++)
        t[a] /= l;
    b[0] = n[1] * t[2] - n[2] * t[1];
    b[1] = n[2] * t[0] - n[0] * t[2];
    b[2] = n[0] * t[1] - n[1] * t[0];
    double u = r.uniform(), ph = 6.283185307179586 * r.uniform();
    double s = std::sqrt(u), x = s * std::cos(ph), y = s * std::sin(ph);
    double z = std::sqrt(1.0 - u);
    for (int a = 0; a < 3; a++)
        d[a] = x * t[a] + y * b[a] + z * n[a];
}

/* The nearest surface along o + t d (t > 0): the room's walls from inside
 * or a block's faces from outside. Writes the hit point and the surface's
 * normal (facing the ray's side). */
void room_hit(const double o[3], const double d[3], double p[3],
              double n[3])
{
    double best = 1e300;
    int axis = 0;
    double sgn = 1.0;
    for (int a = 0; a < 3; a++) {
        if (d[a] == 0.0)
            continue;
        double t = ((d[a] > 0 ? ROOM.hi[a] : ROOM.lo[a]) - o[a]) / d[a];
        if (t > 0 && t < best) {
            best = t;
            axis = a;
            sgn = d[a] > 0 ? -1.0 : 1.0;
        }
    }
    for (const Box &bx : BLOCKS) {
        double t0 = 0.0, t1 = 1e300;
        int ax = -1;
        for (int a = 0; a < 3; a++) {
            if (d[a] == 0.0) {
                if (o[a] < bx.lo[a] || o[a] > bx.hi[a])
                    t1 = -1.0;
                continue;
            }
            double ta = (bx.lo[a] - o[a]) / d[a], tb = (bx.hi[a] - o[a]) / d[a];
            if (ta > tb)
                std::swap(ta, tb);
            if (ta > t0) {
                t0 = ta;
                ax = a;
            }
            t1 = std::min(t1, tb);
        }
        if (ax >= 0 && t0 <= t1 && t0 > 1e-9 && t0 < best) {
            best = t0;
            axis = ax;
            sgn = d[ax] > 0 ? -1.0 : 1.0;
        }
    }
    for (int a = 0; a < 3; a++) {
        p[a] = o[a] + best * d[a];
        n[a] = a == axis ? sgn : 0.0;
    }
}

/* n photons from a square light of side 0.2 in the ceiling, cosine
 * emission, one stored at every hit, continued with probability 0.6 (the
 * albedo: the power stays) into a cosine-distributed bounce. */
void make_room_cloud(Cloud &c, size_t n, uint64_t seed)
{
    Rng r{seed};
    c.xyz.resize(3 * n);
    c.dir.resize(3 * n);
    c.power.resize(3 * n);
    size_t i = 0, paths = 0;
    while (i < n) {
        paths++;
        double o[3] = {0.4 + 0.2 * r.uniform(), 1.0 - 1e-9,
                       0.4 + 0.2 * r.uniform()};
        const double down[3] = {0.0, -1.0, 0.0};
        double d[3], p[3], nn[3];
        cosine_dir(r, down, d);
        for (;;) {
            room_hit(o, d, p, nn);
            for (int a = 0; a < 3; a++) {
                c.xyz[3 * i + a] = (float)p[a];
                c.dir[3 * i + a] = (float)d[a];
            }
            c.power[3 * i] = 1e-6f;
            c.power[3 * i + 1] = 0.9e-6f;
            c.power[3 * i + 2] = 0.8e-6f;
            if (++i == n || r.uniform() >= 0.6)
                break;
            for (int a = 0; a < 3; a++)
                o[a] = p[a] + 1e-7 * nn[a];
            cosine_dir(r, nn, d);
        }
    }
    (void)paths;
}

/* Is p (on the floor) under a block? */
bool under_block(const float p[3])
{
    for (const Box &bx : BLOCKS)
        if (p[0] >= bx.lo[0] && p[0] <= bx.hi[0] && p[2] >= bx.lo[2] &&
            p[2] <= bx.hi[2])
            return true;
    return false;
}

/* nq points uniformly on the six faces of the room. */
void room_queries(std::vector<float> &q, size_t nq, uint64_t seed)
{
    Rng r{seed};
    q.resize(3 * nq);
    for (size_t i = 0; i < nq;) {
        float *p = &q[3 * i];
        int face = (int)(r.next() % 6), a = face / 2;
        p[a] = face % 2 ? 1.0f : 0.0f;
        p[(a + 1) % 3] = (float)r.uniform();
        p[(a + 2) % 3] = (float)r.uniform();
        if (face == 2 && under_block(p))
            continue;
        i++;
    }
}

void check(qmc_status st, const char *what)
{
    if (st != QMC_OK) {
        std::fprintf(stderr, "bench_photonmap: %s: %s\n", what,
                     qmc_status_string(st));
        std::exit(1);
    }
}

qmc_photonmap *build_map(const Cloud &c, qmc_photonmap_mode mode,
                         double *balance_s)
{
    qmc_photonmap_options o;
    qmc_photonmap_options_default(&o);
    o.mode = mode;
    qmc_photonmap *m = nullptr;
    size_t n = c.kdtree_get_point_count();
    check(qmc_photonmap_create(&m, &o), "create");
    check(qmc_photonmap_reserve(m, n), "reserve");
    for (size_t i = 0; i < n; i++) {
        qmc_photon p;
        std::memcpy(p.pos, &c.xyz[3 * i], sizeof p.pos);
        std::memcpy(p.dir, &c.dir[3 * i], sizeof p.dir);
        std::memcpy(p.power, &c.power[3 * i], sizeof p.power);
        p.flags = 0;
        check(qmc_photonmap_store_photon(m, &p), "store");
    }
    double t0 = now();
    check(qmc_photonmap_balance(m), "balance");
    *balance_s = now() - t0;
    return m;
}

struct Sum {
    double power;
    size_t count;
};

void visit_sum(const qmc_photon *p, float, void *user)
{
    Sum *s = static_cast<Sum *>(user);
    s->power += p->power[0];
    s->count++;
}

/* nanoflann result set for a closed ball that sums the host's powers. */
struct SumResult {
    float r2;
    const float *power;
    Sum sum{0.0, 0};
    size_t size() const { return sum.count; }
    bool full() const { return true; }
    bool addPoint(float d2, uint32_t i)
    {
        if (d2 <= r2) {
            sum.power += power[3 * i];
            sum.count++;
        }
        return true;
    }
    /* nanoflann keeps points with d2 < worstDist(): one ulp more makes
     * its ball closed, as the photon map's */
    float worstDist() const { return std::nextafter(r2, FLT_MAX); }
};

/* Bounded max-heap k-NN over all points: the brute-force reference. */
float brute_knn(const Cloud &c, const float *q, size_t k,
                std::vector<float> &heap)
{
    heap.clear();
    size_t n = c.kdtree_get_point_count();
    const float *p = c.xyz.data();
    for (size_t i = 0; i < n; i++, p += 3) {
        float dx = q[0] - p[0], dy = q[1] - p[1], dz = q[2] - p[2];
        float d2 = dx * dx + dy * dy + dz * dz;
        if (heap.size() < k) {
            heap.push_back(d2);
            std::push_heap(heap.begin(), heap.end());
        } else if (d2 < heap.front()) {
            std::pop_heap(heap.begin(), heap.end());
            heap.back() = d2;
            std::push_heap(heap.begin(), heap.end());
        }
    }
    return heap.front(); /* the k-th smallest distance */
}

Sum brute_ball(const Cloud &c, const float *q, float r2)
{
    Sum s{0.0, 0};
    size_t n = c.kdtree_get_point_count();
    const float *p = c.xyz.data();
    for (size_t i = 0; i < n; i++, p += 3) {
        float dx = q[0] - p[0], dy = q[1] - p[1], dz = q[2] - p[2];
        if (dx * dx + dy * dy + dz * dz <= r2) {
            s.power += c.power[3 * i];
            s.count++;
        }
    }
    return s;
}

/* Everything measured for one contender (queries per second). */
struct Rates {
    std::vector<double> build, ball[2], knn[2], knn_decoded[2];
};

const size_t KS[2] = {50, 200};

void run(size_t n, bool surface, size_t nq, size_t nb, int repeat)
{
    Cloud c;
    std::vector<float> q(3 * nq);
    if (surface) {
        make_room_cloud(c, n, 12345 + n);
        room_queries(q, nq, 778);
    } else {
        make_cloud(c, n, 12345 + n);
        Rng r{777};
        for (size_t i = 0; i < nq; i++) {
            size_t pick = (size_t)(r.next() % n);
            for (int a = 0; a < 3; a++)
                q[3 * i + a] = c.xyz[3 * pick + a] +
                               (float)((r.uniform() - 0.5) * 2e-4);
        }
    }

    Rates ours[2], nano, brute;
    std::vector<double> balance_only[2];
    qmc_photonmap *map[2] = {nullptr, nullptr};
    Tree *tree = nullptr;
    size_t map_bytes[2] = {0, 0}, map_mem[2] = {0, 0}, tree_bytes = 0;
    for (int rep = 0; rep < repeat; rep++) {
        for (int md = 0; md < 2; md++) {
            qmc_photonmap_destroy(map[md]);
            double bal = 0.0, t0 = now();
            map[md] = build_map(c, (qmc_photonmap_mode)md, &bal);
            ours[md].build.push_back(now() - t0);
            balance_only[md].push_back(bal);
        }
        delete tree;
        double t0 = now();
        tree = new Tree(3, c, nanoflann::KDTreeSingleIndexAdaptorParams(10));
        nano.build.push_back(now() - t0);
    }
    for (int md = 0; md < 2; md++) {
        map_bytes[md] = qmc_photonmap_photon_bytes(map[md]);
        map_mem[md] = qmc_photonmap_memory_bytes(map[md]);
    }
    tree_bytes = tree->usedMemory(*tree);

    /* per-query radii: halfway (in squared distance) between the 50th and
     * the 51st nearest photon (200th, 201st), from the photon map and
     * checked against nanoflann; every contender gets the same r*r */
    std::vector<float> r2[2], rad[2], kth[2];
    std::vector<uint32_t> idx(201), nidx(201);
    std::vector<float> d2(201), nd2(201);
    size_t knn_mismatch = 0;
    for (int kk = 0; kk < 2; kk++) {
        size_t k = KS[kk];
        r2[kk].resize(nq);
        rad[kk].resize(nq);
        kth[kk].resize(nq);
        for (size_t i = 0; i < nq; i++) {
            size_t f = 0;
            check(qmc_photonmap_knn_index(map[0], &q[3 * i], k + 1, INFINITY,
                                          idx.data(), d2.data(), &f),
                  "knn");
            tree->knnSearch(&q[3 * i], k + 1, nidx.data(), nd2.data());
            knn_mismatch += nd2[k] != d2[k] || nd2[k - 1] != d2[k - 1];
            kth[kk][i] = d2[k - 1];
            rad[kk][i] = std::sqrt(0.5f * (d2[k - 1] + d2[k]));
            r2[kk][i] = rad[kk][i] * rad[kk][i];
        }
    }

    /* timing */
    volatile double sink = 0.0;
    size_t found_ours[2] = {0, 0}, found_nano[2] = {0, 0};
    size_t found_brute[2] = {0, 0}, found_ours_b[2] = {0, 0};
    size_t brute_knn_mismatch = 0;
    size_t decoded_mismatch = 0;
    std::vector<qmc_photon> out(201);
    std::vector<float> heap;
    heap.reserve(256);
    for (int rep = 0; rep < repeat; rep++) {
        for (int kk = 0; kk < 2; kk++) {
            /* ball */
            for (int md = 0; md < 2; md++) {
                Sum s{0.0, 0};
                double t0 = now();
                for (size_t i = 0; i < nq; i++)
                    check(qmc_photonmap_range(map[md], &q[3 * i],
                                              rad[kk][i], visit_sum,
                                              &s, nullptr),
                          "range");
                ours[md].ball[kk].push_back((double)nq / (now() - t0));
                sink = sink + s.power;
                found_ours[kk] = s.count;
            }
            {
                size_t total = 0;
                double t0 = now();
                for (size_t i = 0; i < nq; i++) {
                    SumResult res{r2[kk][i], c.power.data()};
                    tree->radiusSearchCustomCallback(&q[3 * i], res,
                                                     nanoflann::SearchParams(
                                                         32, 0.0f, false));
                    sink = sink + res.sum.power;
                    total += res.sum.count;
                }
                nano.ball[kk].push_back((double)nq / (now() - t0));
                found_nano[kk] = total;
            }
            {
                size_t total = 0;
                double t0 = now();
                for (size_t i = 0; i < nb; i++) {
                    Sum s = brute_ball(c, &q[3 * i], r2[kk][i]);
                    sink = sink + s.power;
                    total += s.count;
                }
                brute.ball[kk].push_back((double)nb / (now() - t0));
                found_brute[kk] = total;
                Sum s{0.0, 0};
                for (size_t i = 0; i < nb; i++)
                    check(qmc_photonmap_range(map[0], &q[3 * i],
                                              rad[kk][i], visit_sum,
                                              &s, nullptr),
                          "range");
                found_ours_b[kk] = s.count;
            }
            /* k nearest */
            size_t k = KS[kk];
            for (int md = 0; md < 2; md++) {
                double t0 = now(), acc = 0.0;
                for (size_t i = 0; i < nq; i++) {
                    size_t f = 0;
                    check(qmc_photonmap_knn_index(map[md], &q[3 * i], k,
                                                  INFINITY, idx.data(),
                                                  d2.data(), &f),
                          "knn");
                    acc += d2[f - 1];
                }
                ours[md].knn[kk].push_back((double)nq / (now() - t0));
                sink = sink + acc;
            }
            /* k nearest, decoded: what a density estimate asks for */
            for (int md = 0; md < 2; md++) {
                double t0 = now(), acc = 0.0;
                for (size_t i = 0; i < nq; i++) {
                    size_t f = 0;
                    check(qmc_photonmap_knn(map[md], &q[3 * i], k, INFINITY,
                                            out.data(), d2.data(), &f),
                          "knn");
                    acc += d2[f - 1] + out[f - 1].power[0];
                }
                ours[md].knn_decoded[kk].push_back((double)nq /
                                                   (now() - t0));
                sink = sink + acc;
            }
            if (rep == 0)
                for (size_t i = 0; i < nq; i += 97) {
                    size_t f = 0;
                    check(qmc_photonmap_knn(map[0], &q[3 * i], k, INFINITY,
                                            out.data(), d2.data(), &f),
                          "knn");
                    const float *p = out[f - 1].pos, *c0 = &q[3 * i];
                    float dx = c0[0] - p[0], dy = c0[1] - p[1],
                          dz = c0[2] - p[2];
                    decoded_mismatch += f != k || d2[f - 1] != kth[kk][i] ||
                                        dx * dx + dy * dy + dz * dz !=
                                            d2[f - 1];
                }
            {
                double t0 = now(), acc = 0.0;
                for (size_t i = 0; i < nq; i++) {
                    tree->knnSearch(&q[3 * i], k, nidx.data(), nd2.data());
                    acc += nd2[k - 1];
                }
                nano.knn[kk].push_back((double)nq / (now() - t0));
                sink = sink + acc;
            }
            {
                double t0 = now();
                for (size_t i = 0; i < nb; i++) {
                    float dk = brute_knn(c, &q[3 * i], k, heap);
                    brute_knn_mismatch += rep == 0 && dk != kth[kk][i];
                }
                brute.knn[kk].push_back((double)nb / (now() - t0));
            }
        }
    }

    int agree = knn_mismatch == 0 && brute_knn_mismatch == 0 &&
                decoded_mismatch == 0 &&
                found_ours[0] == found_nano[0] &&
                found_ours[1] == found_nano[1] &&
                found_ours_b[0] == found_brute[0] &&
                found_ours_b[1] == found_brute[1];
    std::printf("\n%s: N = %zu %s, %zu queries (%zu for brute force), "
                "median of %d runs, 1 thread, thread CPU time\n",
                surface ? "surface" : "light", n,
                surface ? "photons traced in a room with two blocks, queries "
                          "on its faces"
                        : "photon-like points around a light and on a floor, "
                          "queries at photons",
                nq, nb, repeat);
    std::printf("mean photons per ball: %.1f and %.1f\n",
                (double)found_ours[0] / (double)nq,
                (double)found_ours[1] / (double)nq);
    std::printf("%-26s %12s %12s %12s %12s %9s %9s\n", "", "qmc compact",
                "qmc full", "nanoflann", "brute", "cmp/nano", "full/nano");
    std::printf("%-26s %12.3f %12.3f %12.3f %12s %9.2f %9.2f\n",
                "build seconds", median(ours[0].build), median(ours[1].build),
                median(nano.build), "-", ratio(ours[0].build, nano.build),
                ratio(ours[1].build, nano.build));
    std::printf("%-26s %12.3f %12.3f %12s %12s\n", "  of which balance",
                median(balance_only[0]), median(balance_only[1]), "-", "-");
    for (int kk = 0; kk < 2; kk++) {
        char label[64];
        std::snprintf(label, sizeof label, "ball (~%zu) queries/s", KS[kk]);
        double a = median(ours[0].ball[kk]), b = median(ours[1].ball[kk]),
               nn = median(nano.ball[kk]);
        std::printf("%-26s %12.0f %12.0f %12.0f %12.1f %9.2f %9.2f\n", label,
                    a, b, nn, median(brute.ball[kk]),
                    ratio(ours[0].ball[kk], nano.ball[kk]),
                    ratio(ours[1].ball[kk], nano.ball[kk]));
    }
    for (int kk = 0; kk < 2; kk++) {
        char label[64];
        std::snprintf(label, sizeof label, "k-NN (k=%zu) queries/s", KS[kk]);
        double a = median(ours[0].knn[kk]), b = median(ours[1].knn[kk]),
               nn = median(nano.knn[kk]);
        std::printf("%-26s %12.0f %12.0f %12.0f %12.1f %9.2f %9.2f\n", label,
                    a, b, nn, median(brute.knn[kk]),
                    ratio(ours[0].knn[kk], nano.knn[kk]),
                    ratio(ours[1].knn[kk], nano.knn[kk]));
    }
    for (int kk = 0; kk < 2; kk++) {
        char label[64];
        std::snprintf(label, sizeof label, "k-NN decoded (k=%zu)", KS[kk]);
        double a = median(ours[0].knn_decoded[kk]),
               b = median(ours[1].knn_decoded[kk]), nn = median(nano.knn[kk]);
        std::printf("%-26s %12.0f %12.0f %12.0f %12s %9.2f %9.2f\n", label,
                    a, b, nn, "-",
                    ratio(ours[0].knn_decoded[kk], nano.knn[kk]),
                    ratio(ours[1].knn_decoded[kk], nano.knn[kk]));
    }
    std::printf("%-26s %12.1f %12.1f %12.1f %12.1f\n",
                "bytes per photon", (double)map_bytes[0] / (double)n,
                (double)map_bytes[1] / (double)n,
                (double)tree_bytes / (double)n + 12.0, 12.0);
    std::printf("%-26s %12.1f %12.1f\n", "  heap bytes per photon",
                (double)map_mem[0] / (double)n,
                (double)map_mem[1] / (double)n);
    std::printf("(nanoflann and brute force: index + the host's positions; "
                "the host's power and direction come on top)\n");
    std::printf("results agree (ball counts, k-th distances): %s\n",
                agree ? "yes" : "NO");
    if (!agree)
        std::printf("  knn mismatches %zu / brute %zu / decoded %zu; "
                    "ball ours %zu %zu "
                    "nano %zu %zu; brute subset ours %zu %zu brute %zu %zu\n",
                    knn_mismatch, brute_knn_mismatch, decoded_mismatch,
                    found_ours[0],
                    found_ours[1], found_nano[0], found_nano[1],
                    found_ours_b[0], found_ours_b[1], found_brute[0],
                    found_brute[1]);
    (void)sink;
    qmc_photonmap_destroy(map[0]);
    qmc_photonmap_destroy(map[1]);
    delete tree;
}

std::vector<size_t> parse_list(const char *s)
{
    std::vector<size_t> v;
    while (*s) {
        char *end = nullptr;
        double x = std::strtod(s, &end);
        if (end == s || x < 1)
            break;
        v.push_back((size_t)x);
        s = *end == ',' ? end + 1 : end;
    }
    return v;
}

} // namespace

int main(int argc, char **argv)
{
    std::vector<size_t> ns = {1000000, 4000000};
    int dists = 3; /* bit 0: light, bit 1: surface */
    size_t nq = 50000, nb = 20;
    int repeat = 5;
    for (int i = 1; i + 1 < argc; i += 2) {
        std::string a = argv[i];
        if (a == "--n")
            ns = parse_list(argv[i + 1]);
        else if (a == "--dist") {
            std::string d = argv[i + 1];
            dists = d == "light" ? 1 : d == "surface" ? 2 : d == "both" ? 3 : 0;
        } else if (a == "--queries")
            nq = (size_t)std::strtoull(argv[i + 1], nullptr, 10);
        else if (a == "--brute")
            nb = (size_t)std::strtoull(argv[i + 1], nullptr, 10);
        else if (a == "--repeat")
            repeat = std::atoi(argv[i + 1]);
        else {
            std::fprintf(stderr, "usage: %s [--n N[,N...]] "
                                 "[--dist light|surface|both] [--queries Q] "
                                 "[--brute B] [--repeat R]\n",
                         argv[0]);
            return 2;
        }
    }
    if (ns.empty() || nq < 1 || repeat < 1 || dists == 0) {
        std::fprintf(stderr, "bench_photonmap: bad arguments\n");
        return 2;
    }
    if (nb > nq)
        nb = nq;
    std::printf("bench_photonmap: libqmcgi %s against nanoflann %d.%d.%d\n",
                qmc_version_string(), NANOFLANN_VERSION >> 8,
                NANOFLANN_VERSION >> 4 & 0xf, NANOFLANN_VERSION & 0xf);
    for (int d = 0; d < 2; d++)
        if (dists >> d & 1)
            for (size_t n : ns)
                run(n, d == 1, nq, nb, repeat);
    return 0;
}
