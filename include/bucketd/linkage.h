/* SPDX-License-Identifier: MIT */
/*
 * linkage.h - a front's linkage in the vector loops of Hall & McAree
 * (2005): its description and the tables derived from it (front.c), the
 * constraints C, the Jacobians and the outputs (docs/model.md, "The
 * linkage", "Fronts").
 *
 * Pure: every function works on the numbers it is given. A leaf: it
 * includes no other bucketd header (machine.h builds struct bkd_linkage
 * from a configuration).
 *
 * Vectors are numbered in the order of the front's description (the
 * face shovel's vector k of the paper at index k-1, k-2 past 12). Matrices are column-major
 * (LAPACK order): element (row r, column c) of an R x C matrix is m[r + R*c].
 */
#ifndef BUCKETD_LINKAGE_H
#define BUCKETD_LINKAGE_H

#include <stdbool.h>
#include <stddef.h>

/*
 * Sizes of the largest front (front.c describes each front): every array
 * of the core is sized for it, so no front allocates.
 */
#define BKD_NVEC 16 /* vectors of a front (the face shovel's 15 + 1 spare) */
#define BKD_NTERM 24 /* vectors in all loops together */
#define BKD_NC   8  /* constraints: 2 per loop */
#define BKD_NLOOP (BKD_NC / 2)
#define BKD_NTH  8  /* tracked angles theta_v: moving bodies + cylinders */
#define BKD_NDC  12 /* fixed lengths dc */
#define BKD_NDV  3  /* measured lengths dv: boom, stick, bucket cylinder */
#define BKD_NPHI 7  /* fixed angles phi_c */
#define BKD_NBODY 6 /* moving bodies of a front */
#define BKD_NDYAD 6 /* circle intersections of assembly and its inverse */
#define BKD_NSTEP 32 /* steps of a plan */
#define BKD_NPINS 13 /* pins a..l and t (enum bkd_pin of config.h) */

/*
 * The face shovel's indices (its description in front.c lists its
 * vectors in Hall & McAree's order, so these are the paper's): tests,
 * calibration's report and the trace generator name its angles by them.
 * theta_v = [t1 t2 t3 t5 t9 t10 t14 t15].
 */
enum bkd_theta {
	BKD_TH1, BKD_TH2, BKD_TH3, BKD_TH5, BKD_TH9, BKD_TH10, BKD_TH14, BKD_TH15
};

/* dc = [d1 d2 d3 d4 d6 d7 d8 d9 d11 d13 d14 d16] of the face shovel. */
enum bkd_dc {
	BKD_D1, BKD_D2, BKD_D3, BKD_D4, BKD_D6, BKD_D7, BKD_D8, BKD_D9,
	BKD_D11, BKD_D13, BKD_D14, BKD_D16
};

/* Index of each measured length in dv: the boom, stick and bucket
 * cylinders, in the order of enum bkd_cyl (machine.c checks it), for
 * every front; d5, d10, d15 of the face shovel. */
enum bkd_dv { BKD_D5, BKD_D10, BKD_D15 };

/* phi_c = [t4, t6-t2, t7, t8-t1, t11-t1, t13-t9, t16-t2] of the face shovel. */
enum bkd_phi {
	BKD_PHI4, BKD_PHI6_2, BKD_PHI7, BKD_PHI8_1, BKD_PHI11_1, BKD_PHI13_9,
	BKD_PHI16_2
};

/*
 * A front as its designer writes it (front.c, one screen each;
 * docs/model.md, "Fronts"). Pins are letters of enum bkd_pin ('a'..'l',
 * 't'); a pin pair "xy" is the vector from x to y.
 */
struct bkd_front_desc {
	const char *pins;      /* the [pins] it uses */
	const char *house;     /* pins on the house (its vectors are fixed) */
	struct { const char *name, *pins; } body[BKD_NBODY]; /* moving bodies */
	const char *cylinder[BKD_NDV]; /* boom, stick, bucket: pin pairs */
	/* the vectors, in the order C sums them and the parameters are
	 * numbered: each joins two pins of one body, the house or a cylinder;
	 * a body's first vector is its reference (its angle is tracked) */
	const char *vectors;
	const char *loop[BKD_NLOOP]; /* each a signed sum of vectors, = 0 */
	const char *output[3]; /* boom, stick, bucket angle: pin pairs; the
				* last one ends at the tooth tip */
};

/* The table of fronts (gpsd's driver table in spirit; front.c): the
 * description of front id ([machine] front), NULL if none, and the
 * names, indexed by id. */
const struct bkd_front_desc *front_desc(int id);
const char *const *front_names_table(size_t *n);

/* Where a vector's length comes from. */
enum bkd_len_src { BKD_LEN_DC, BKD_LEN_DV };

/* One vector of a front, as the solver reads it (front_derive()). */
struct bkd_vec {
	signed char from, to;  /* pins (enum bkd_pin) */
	signed char src;       /* enum bkd_len_src */
	signed char len;       /* index into dc or dv */
	signed char col;       /* column of theta_v it turns with, -1 for the house */
	signed char phi;       /* index into phi_c added to it, -1 for none */
};

/* One vector in one loop: rows 2*loop (real) and 2*loop+1 (imaginary);
 * the vector's own fields copied in, so the solver's loops read one
 * table. */
struct bkd_term {
	double sign;           /* +1 or -1 */
	int vec, loop, row;    /* row = 2 * loop */
	int col, src, len, phi; /* of the vector (struct bkd_vec) */
};

/* The terms of one kind, in order: indices into bkd_front.term. */
struct bkd_term_list {
	int n;
	int i[BKD_NTERM];
};

/*
 * An output direction (boom, stick, bucket): one of the vectors (vec >=
 * 0, its length and angle as the parameters have them), or a fixed
 * offset on a body (vec = -1: len, and off added to theta_v[col];
 * machine.c sets them, and coff, soff = cos, sin of off, from the pins).
 * A chord is the same: a pin pair of one body that no vector joins,
 * which placement needs (the backhoe's boom a->f), at its nominal length.
 */
struct bkd_output {
	int vec, col;
	double len, off, coff, soff;
	int from, to;          /* pins */
};

#define BKD_NCHORD 4

/*
 * A circle intersection: pin x from the placed pins p and q, along the
 * vectors vp (p-x) and vq (q-x); the closure is the side of p->q that x
 * takes (the sign of (q - p) x (x - p)).
 */
struct bkd_dyad {
	signed char x, p, q, vp, vq;
};

/* How a pin is placed from a placed one: along vector vec (or, if
 * chord, along chord vec), forwards (to = from + d z) or backwards
 * (from = to - d z). */
struct bkd_place {
	signed char vec, back, chord;
};

/*
 * A plan: the steps that place every pin from the house pins, given
 * either the measured lengths (assembly) or the bodies of the three
 * outputs (the inverse). A step places a pin along a fixed vector of a
 * body whose angle is known (PLACE), intersects two circles (DYAD: the
 * angles of both vectors' bodies follow), or takes a cylinder's angle
 * and length from its placed pins (CLOSE). Where no intersection places
 * the next body, one angle is searched: search >= 0 is its column, the
 * steps [0, search_end) follow from it, and their last one closes
 * cylinder search_cyl, whose measured length the search must meet.
 */
enum bkd_step_kind { BKD_STEP_PLACE, BKD_STEP_DYAD, BKD_STEP_CLOSE };

struct bkd_step {
	signed char kind;      /* enum bkd_step_kind */
	signed char i;         /* index into place[] / the front's dyads / the cylinders */
	signed char vec, back; /* PLACE: the vector, and whether from = to - d z */
	signed char chord;     /* PLACE: vec is a chord */
	signed char vq_used;   /* DYAD: a later step places a pin by its q body's angle */
};

struct bkd_plan {
	int nstep;
	struct bkd_step step[BKD_NSTEP];
	int search;            /* column searched, -1 for none */
	int search_end;
	int search_cyl;
};

/* A front as the solver reads it, derived once from its description
 * (front_derive()): the vectors, the loops' terms, the outputs, the
 * pins' placement, and the plans of assembly and of its inverse. */
struct bkd_front {
	const struct bkd_front_desc *desc;
	int nvec, nterm, ndc, nphi, nth;
	struct bkd_vec vec[BKD_NVEC];
	struct bkd_term term[BKD_NTERM];
	/* the terms that turn with a tracked angle, that have a measured
	 * length, a fixed length, a fixed angle: J and each dC/dp reads one */
	struct bkd_term_list tbody, tdv, tdc, tphi;
	struct bkd_output out[3];
	int nchord;
	struct bkd_output chord[BKD_NCHORD];
	int cyl_vec[BKD_NDV];      /* the vector of each cylinder */
	int th_vec[BKD_NTH];       /* the vector whose angle each theta_v is */
	int nhouse, house_pin[BKD_NPINS]; /* the house pins */
	int nplace;
	struct bkd_place place[BKD_NVEC];  /* all pins of a state, from a */
	int ndyad;                 /* dyads of both plans */
	int nclosure;              /* the first nclosure: assembly's, the closure */
	struct bkd_dyad dyad[BKD_NDYAD];
	struct bkd_plan plan;      /* assembly: lengths -> angles */
	struct bkd_plan inverse;   /* outputs' angles -> angles and lengths */
};

/*
 * Derive the front f from its description: 0, or -1 with a message
 * naming what does not fit (a vector on no body, a loop that is not a
 * cycle, a body whose angle no vector carries, more than one angle to
 * search, a front that is not square).
 */
int front_derive(const struct bkd_front_desc *desc, struct bkd_front *f, char *err, size_t errlen);

/* The index (enum bkd_pin) of pin letter c, -1 if none. */
int front_pin_index(char c);

/*
 * The parameters that the tracker may deform: the design lengths and angles
 * and the measured lengths dv (enum bkd_dv). Entries past the front's
 * counts stay 0. front: the front they belong to (the model's).
 */
struct bkd_params {
	const struct bkd_front *front;
	double dc[BKD_NDC];
	double phi[BKD_NPHI];
	double dv[BKD_NDV];
};

/*
 * The closure (assembly mode): which of the two circle intersections each
 * dyad of the assembly takes, as the sign of a cross product (+1 or -1),
 * taken from the pin pose. The face shovel's: the boom four-bar (f from g
 * and b), the stick loop (j from i and d) and the bucket loop (l from k
 * and h).
 */
enum bkd_loop { BKD_LOOP_BOOM, BKD_LOOP_STICK, BKD_LOOP_BUCKET };
#define BKD_LOOP_COUNT BKD_NDYAD

/*
 * How a cylinder's slopes in its own output's angle are found
 * (assembly_length_slopes()): turning rigidly (turn: pin moving turns
 * about pivot, the other end fixed stays) or through the inverse plan's
 * steps in mask.
 */
struct bkd_slope {
	bool turn;
	int fixed, pivot, moving;
	unsigned mask;
};

/* The machine model derived from the pins (machine_from_config()). */
struct bkd_linkage {
	struct bkd_front front;         /* the front's tables (nominal.front points here) */
	struct bkd_params nominal;      /* dc, phi_c; dv at the pin pose */
	double theta_pin[BKD_NTH];      /* theta_v at the pin pose */
	int sign[BKD_LOOP_COUNT];       /* side of each dyad (front.dyad) at the pin pose */
	double dv_min[BKD_NDV];         /* retracted pin-to-pin length, m */
	double dv_max[BKD_NDV];         /* retracted + stroke, m */
	/*
	 * The search branch (a front whose assembly searches an angle, the
	 * face shovel's boom): the interval of that angle around the pin pose
	 * on which its dyads assemble in their closure and the closing
	 * cylinder's length is monotone in it (assembly.c solves for the
	 * angle on it), and that length at the two ends.
	 */
	double search_lo, search_hi;
	double search_len_lo, search_len_hi;
	/* the house pins relative to a, from nominal's dc and phi_c
	 * (assembly_prepare()): assembly always places the house there */
	double house[BKD_NPINS][2];
	/* how each cylinder's length changes with its output's angle
	 * (assembly_prepare()) */
	struct bkd_slope slope[BKD_NDV];
};

/* The outputs (docs/model.md, "The tracker", step 5): the directions of
 * the front's three output pin pairs (the face shovel's a->i, i->k,
 * k->t; the backhoe's a->f, f->i, i->t). */
struct bkd_pose {
	double boom_angle;
	double stick_angle;
	double bucket_angle;
	double tip_x, tip_y; /* tooth tip, origin at pin a */
};

/* C(d, theta) (8). */
void linkage_constraints(const struct bkd_params *p, const double th[BKD_NTH],
			 double c[BKD_NC]);

/* Euclidean norm of C. */
double linkage_residual(const struct bkd_params *p, const double th[BKD_NTH]);

/* J = dC/dtheta_v, 8x8 column-major. */
void linkage_jacobian(const struct bkd_params *p, const double th[BKD_NTH],
		      double j[BKD_NC * BKD_NTH]);

/* dC/ddv (8x3), dC/ddc (8x12), dC/dphi_c (8x7), column-major. */
void linkage_dc_ddv(const struct bkd_params *p, const double th[BKD_NTH],
		    double out[BKD_NC * BKD_NDV]);
void linkage_dc_ddc(const struct bkd_params *p, const double th[BKD_NTH],
		    double out[BKD_NC * BKD_NDC]);
void linkage_dc_dphi(const struct bkd_params *p, const double th[BKD_NTH],
		     double out[BKD_NC * BKD_NPHI]);

/*
 * d sigma / d p = u^T (dJ/dp) v for every parameter: theta_v (8), dv (3),
 * dc (12) and phi_c (7), with u, v the left and right singular vectors of
 * the smallest singular value of J.
 */
void linkage_dsigma(const struct bkd_params *p, const double th[BKD_NTH],
		    const double u[BKD_NC], const double v[BKD_NTH],
		    double ds_dth[BKD_NTH], double ds_ddv[BKD_NDV],
		    double ds_ddc[BKD_NDC], double ds_dphi[BKD_NPHI]);

/*
 * The total derivative (the paper's dagger) of sigma for parameters that
 * move while theta_v follows C = 0:
 *   dsigma+/dp = dsigma/dp - (dC/dp)^T w,  w = J^-T dsigma/dtheta_v.
 * Inputs: w and the partials from linkage_dsigma(). Any output may be
 * NULL (not computed). The tracker calls this; tests check it against
 * finite differences of sigma along the constraint manifold.
 */
void linkage_dsigma_total(const struct bkd_params *p, const double th[BKD_NTH],
			  const double w[BKD_NC], const double ds_ddv[BKD_NDV],
			  const double ds_ddc[BKD_NDC], const double ds_dphi[BKD_NPHI],
			  double t_dv[BKD_NDV], double t_dc[BKD_NDC],
			  double t_phi[BKD_NPHI]);

/*
 * One block of it from that block's dC/dp (np columns, column-major, e.g.
 * from linkage_dc_ddv_trig()): out = ds_dp - (dC/dp)^T w. The tracker
 * forms each dC/dp once per step and uses it here and in Algorithm 3's
 * eq. 12.
 */
void linkage_dsigma_total_block(const double *dcdp, int np, const double w[BKD_NC],
				const double *ds_dp, double *out);

/*
 * An upper bound on |t_dv . ddv|, the predicted change of sigma
 * (linkage_dsigma_total()'s t_dv, dotted with ddv), that holds for any
 * unit u, v and needs neither: j is J, gdv its dC/ddv, lo > 0 a proven
 * lower bound on sigma_min(J). In the model each tracked angle turns only
 * its own column of J, rotating each loop's pair of rows by 90 degrees,
 * and each measured length appears in one vector of one loop, so
 * |ds_dth| <= max_i |J e_i|, |ds_ddv . ddv| <= |ddv| and
 * |w| = |J^-T ds_dth| <= max_i |J e_i| / lo: the bound is
 * |ddv| + max_i |J e_i| |gdv ddv| / lo, rounded upwards
 * (docs/model.md, "When the SVD can wait").
 */
double linkage_dsigma_dv_bound(const double j[BKD_NC * BKD_NTH],
			       const double gdv[BKD_NC * BKD_NDV], const double ddv[BKD_NDV],
			       double lo);

/* The rates of the boom, stick and bucket angles of front f for body
 * angle rates thdot: each output angle is its body's angle plus a fixed
 * angle, so its rate is that body's. */
void linkage_angle_rates(const struct bkd_front *f, const double thdot[BKD_NTH], double rate[3]);

/* The length of output o (0 boom, 1 stick, 2 bucket: to the tip) of m's
 * nominal geometry. */
double linkage_output_len(const struct bkd_linkage *m, int o);

/* Boom, stick, bucket angles and the tooth tip of the state (p, th). */
void linkage_pose(const struct bkd_linkage *m, const struct bkd_params *p,
		  const double th[BKD_NTH], struct bkd_pose *out);

/* The tooth tip of machine m at boom, stick and bucket angles q (the
 * outputs' nominal lengths), filling out. */
void linkage_pose_from_angles(const struct bkd_linkage *m, const double q[3],
			      struct bkd_pose *out);

/* Closure signs of the state (p, th), as in struct bkd_linkage.sign. */
void linkage_closure(const struct bkd_params *p, const double th[BKD_NTH],
		     int sign[BKD_LOOP_COUNT]);

/*
 * Length, cosine and sine of each vector at one state, and the front they
 * belong to. The _trig variants below compute the same numbers, bit for
 * bit, as the functions above from (p, th), with the trigonometry done
 * once: for several of them at one state.
 */
struct bkd_trig {
	const struct bkd_front *front;
	double d[BKD_NVEC], c[BKD_NVEC], s[BKD_NVEC];
};

void linkage_trig(const struct bkd_params *p, const double th[BKD_NTH], struct bkd_trig *tr);
/* linkage_pose() of the state (p, th) whose trigonometry tr is, to the
 * bit: the outputs along a vector take its cosine and sine from tr. */
void linkage_pose_trig(const struct bkd_linkage *m, const struct bkd_params *p,
		       const double th[BKD_NTH], const struct bkd_trig *tr,
		       struct bkd_pose *out);
void linkage_constraints_trig(const struct bkd_trig *tr, double c[BKD_NC]);
double linkage_residual_trig(const struct bkd_trig *tr);
void linkage_jacobian_trig(const struct bkd_trig *tr, double j[BKD_NC * BKD_NTH]);
void linkage_dc_ddv_trig(const struct bkd_trig *tr, double out[BKD_NC * BKD_NDV]);
void linkage_dc_ddc_trig(const struct bkd_trig *tr, double out[BKD_NC * BKD_NDC]);
void linkage_dc_dphi_trig(const struct bkd_trig *tr, double out[BKD_NC * BKD_NPHI]);
void linkage_dsigma_trig(const struct bkd_trig *tr, const double u[BKD_NC],
			 const double v[BKD_NTH], double ds_dth[BKD_NTH],
			 double ds_ddv[BKD_NDV], double ds_ddc[BKD_NDC],
			 double ds_dphi[BKD_NPHI]);
void linkage_closure_trig(const struct bkd_trig *tr, int sign[BKD_LOOP_COUNT]);
/* The closure as numbers: the z-component of each dyad's cross product,
 * whose sign linkage_closure() gives (m^2; 0 at a toggle, and past the
 * front's nclosure). */
void linkage_closure_cross_trig(const struct bkd_trig *tr, double cross[BKD_LOOP_COUNT]);

/* Every pin of the state (relative to a, by enum bkd_pin; the tip and
 * pins the front does not use are left as they are), placed as the
 * front's placement says. */
void linkage_pins_trig(const struct bkd_trig *tr, double pins[BKD_NPINS][2]);

/* The same cross products from the pins themselves: a caller that has
 * them computed as linkage_pins_trig() does gets the same bits. */
void linkage_closure_cross_pins(const struct bkd_front *f, const double pins[BKD_NPINS][2],
				double cross[BKD_LOOP_COUNT]);

/* The length and the angle of vector v of p's front at theta th. */
static inline double linkage_vec_len(const struct bkd_params *p, const struct bkd_vec *v)
{
	return v->src == BKD_LEN_DV ? p->dv[v->len] : p->dc[v->len];
}

static inline double linkage_vec_angle(const struct bkd_params *p, const double th[BKD_NTH],
				       const struct bkd_vec *v)
{
	double a = 0.0;

	if (v->col >= 0)
		a += th[v->col];
	if (v->phi >= 0)
		a += p->phi[v->phi];
	return a;
}

/* Wrap an angle to (-pi, pi]. */
double linkage_wrap(double a);

#endif
