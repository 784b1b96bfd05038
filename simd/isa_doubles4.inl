// Four doubles in a ymm register, for the rows' spans by exact division (kernel.inl, row_spans):
// kDLanes rows at a time. Included inside the namespace of isa_avx2.h and of isa_avx512.h: with
// AVX-512 too, four rows a division were faster than eight in a zmm register (Fillrate/avx512 unlit
// px:250 and px:500 +1.3% and -1.7% against the scanline walk, eight +2.8% and +3.5%: the division
// takes twice as long for twice the rows, and a 500-pixel triangle has about 22 rows in a tile).
inline constexpr int kDLanes = 4;
using vd = __m256d;
static inline vd vd_set1(double a) { return _mm256_set1_pd(a); }
static inline vd vd_lanes() { return _mm256_setr_pd(0.0, 1.0, 2.0, 3.0); }
static inline vd vd_add(vd a, vd b) { return _mm256_add_pd(a, b); }
static inline vd vd_mul(vd a, vd b) { return _mm256_mul_pd(a, b); }
static inline vd vd_div(vd a, vd b) { return _mm256_div_pd(a, b); }
static inline vd vd_ceil(vd a) { return _mm256_ceil_pd(a); }
static inline vd vd_min(vd a, vd b) { return _mm256_min_pd(a, b); }
static inline vd vd_max(vd a, vd b) { return _mm256_max_pd(a, b); }
// a < b ? x : y, lane by lane.
static inline vd vd_select_lt(vd a, vd b, vd x, vd y) { return _mm256_blendv_pd(y, x, _mm256_cmp_pd(a, b, _CMP_LT_OQ)); }
// The lanes (whole numbers within int32) stored as kDLanes int32.
static inline void store_vd_i32(int32_t* p, vd a) { _mm_storeu_si128(reinterpret_cast<__m128i*>(p), _mm256_cvtpd_epi32(a)); }
