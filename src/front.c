/* SPDX-License-Identifier: MIT */
/*
 * front.c - the fronts bucketd can track, each as a description (one
 * screen: bodies, cylinders, vectors, loops, outputs; docs/model.md,
 * "Fronts"), and front_derive(), which turns a description into the
 * tables the solver reads: the vectors with their parameters, the loops'
 * terms, the outputs, how every pin of a state is placed, and the plans
 * of exact assembly and of its inverse (a sequence of rigid placements,
 * circle intersections and at most one angle searched).
 *
 * Pure, a leaf beside linkage.c: no other bucketd header.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "bucketd/linkage.h"

/*
 * The face shovel of Hall & McAree (2005): their sixteen vectors in their
 * order (z12, eliminated by their eq. 2, is absent: loop 4 is their eq. 3).
 */
static const struct bkd_front_desc face_shovel = {
	.pins = "abcdefghijklt",
	.house = "abc",
	.body = { { "boom", "agid" }, { "rocker", "gfeh" }, { "link", "fb" },
		  { "stick", "ijk" }, { "bucket", "klt" } },
	.cylinder = { "ce", "jd", "lh" },
	.vectors = "ag gf fb ba ce ef bc ai ij jd da ik kl lh gh",
	.loop = { "ag gf fb ba", "ce ef fb bc", "ai ij jd da", "ai -ag -gh ik kl lh" },
	.output = { "ai", "ik", "kt" },
};

/*
 * The backhoe: the boom cylinder triangle, the stick cylinder triangle,
 * the bucket cylinder triangle and the bucket four-bar h-j-k-i.
 */
static const struct bkd_front_desc backhoe = {
	.pins = "abcdefghijkt",
	.house = "ab",
	.body = { { "boom", "acdf" }, { "stick", "efghi" }, { "rocker", "hj" },
		  { "link", "jk" }, { "bucket", "ikt" } },
	.cylinder = { "bc", "de", "gj" },
	.vectors = "ab bc ca de ef fd gj jh hg jk ki ih",
	.loop = { "ab bc ca", "de ef fd", "gj jh hg", "-jh jk ki ih" },
	.output = { "af", "fi", "it" },
};

/* The table of fronts, indexed by [machine] front (config.h's enum
 * bkd_front_id; machine.c checks the count). */
static const struct bkd_front_desc *const fronts[] = { &face_shovel, &backhoe };
static const char *const front_names[] = { "face_shovel", "backhoe" };

_Static_assert(sizeof(fronts) / sizeof(fronts[0]) == sizeof(front_names) / sizeof(front_names[0]),
	       "one name per front");

const struct bkd_front_desc *front_desc(int id)
{
	return id >= 0 && id < (int)(sizeof(fronts) / sizeof(fronts[0])) ? fronts[id] : NULL;
}

const char *const *front_names_table(size_t *n)
{
	*n = sizeof(front_names) / sizeof(front_names[0]);
	return front_names;
}

int front_pin_index(char c)
{
	if (c >= 'a' && c <= 'l')
		return c - 'a';
	return c == 't' ? BKD_NPINS - 1 : -1;
}

static int fail(char *err, size_t errlen, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(err, errlen, fmt, ap);
	va_end(ap);
	return -1;
}

static char pin_letter(int p)
{
	return p == BKD_NPINS - 1 ? 't' : (char)('a' + p);
}

/* Which of the house (-2), a cylinder (-3 - cylinder) or a body (0..)
 * holds both pins x and y; -1 for none or several. */
static int holder(const struct bkd_front_desc *d, char x, char y)
{
	int who = -1, n = 0;

	if (strchr(d->house, x) && strchr(d->house, y))
		who = -2, n++;
	for (int c = 0; c < BKD_NDV; c++)
		if (d->cylinder[c] && ((d->cylinder[c][0] == x && d->cylinder[c][1] == y) ||
				       (d->cylinder[c][0] == y && d->cylinder[c][1] == x)))
			who = -3 - c, n++;
	for (int b = 0; b < BKD_NBODY; b++)
		if (d->body[b].name && strchr(d->body[b].pins, x) && strchr(d->body[b].pins, y))
			who = b, n++;
	return n == 1 ? who : -1;
}

/* The vector "xy" or "yx" of f: its index, *sign +1 or -1; -1 if none. */
static int find_vec(const struct bkd_front *f, int x, int y, int *sign)
{
	for (int k = 0; k < f->nvec; k++) {
		if (f->vec[k].from == x && f->vec[k].to == y) {
			*sign = 1;
			return k;
		}
		if (f->vec[k].from == y && f->vec[k].to == x) {
			*sign = -1;
			return k;
		}
	}
	return -1;
}

/* The vectors: their pins, length sources, columns and angles. body_col:
 * each body's column of theta_v (-1 until its first vector). */
static int derive_vectors(const struct bkd_front_desc *d, struct bkd_front *f, char *err,
			  size_t errlen)
{
	int body_col[BKD_NBODY], ndv = 0;

	memset(body_col, -1, sizeof(body_col));
	for (const char *s = d->vectors; *s;) {
		struct bkd_vec *v = &f->vec[f->nvec];
		int who;

		while (*s == ' ')
			s++;
		if (!*s)
			break;
		if (!s[1] || f->nvec == BKD_NVEC || front_pin_index(s[0]) < 0 ||
		    front_pin_index(s[1]) < 0 || !strchr(d->pins, s[0]) || !strchr(d->pins, s[1]))
			return fail(err, errlen, "bad vector at \"%s\"", s);
		who = holder(d, s[0], s[1]);
		if (who == -1)
			return fail(err, errlen, "vector %c%c lies on no one body",
				    s[0], s[1]);
		v->from = (signed char)front_pin_index(s[0]);
		v->to = (signed char)front_pin_index(s[1]);
		v->col = v->phi = -1;
		v->src = who <= -3 ? BKD_LEN_DV : BKD_LEN_DC;
		if (who <= -3) {
			v->len = (signed char)(-3 - who);
			ndv++;
		} else {
			v->len = (signed char)f->ndc++;
		}
		if (who >= 0 && body_col[who] >= 0) {
			v->col = (signed char)body_col[who];
			v->phi = (signed char)f->nphi++;
		} else if (who == -2) {
			v->phi = (signed char)f->nphi++;
		} else {
			if (f->nth == BKD_NTH)
				return fail(err, errlen, "more than %d tracked angles",
					    BKD_NTH);
			v->col = (signed char)f->nth;
			f->th_vec[f->nth++] = f->nvec;
			if (who >= 0)
				body_col[who] = v->col;
			else
				f->cyl_vec[-3 - who] = f->nvec;
		}
		f->nvec++;
		s += 2;
	}
	for (int b = 0; b < BKD_NBODY; b++)
		if (d->body[b].name && body_col[b] < 0)
			return fail(err, errlen, "body %s has no vector",
				    d->body[b].name);
	if (ndv != BKD_NDV || f->ndc > BKD_NDC || f->nphi > BKD_NPHI)
		return fail(err, errlen, "needs each cylinder once, at most %d fixed "
			    "lengths and %d fixed angles", BKD_NDC, BKD_NPHI);
	return 0;
}

/* The loops' terms; each loop must be a cycle of pins (every pin met an
 * even number of times, counting signs). */
static int derive_loops(const struct bkd_front_desc *d, struct bkd_front *f, char *err,
			size_t errlen)
{
	for (int l = 0; l < BKD_NLOOP; l++) {
		int deg[BKD_NPINS] = { 0 };

		if (!d->loop[l])
			return fail(err, errlen, "needs %d loops", BKD_NLOOP);
		for (const char *s = d->loop[l]; *s;) {
			int sign = 1, vs, k;

			while (*s == ' ')
				s++;
			if (!*s)
				break;
			if (*s == '-')
				sign = -1, s++;
			if (!s[0] || !s[1] || f->nterm == BKD_NTERM)
				return fail(err, errlen, "bad loop %d", l + 1);
			k = find_vec(f, front_pin_index(s[0]), front_pin_index(s[1]), &vs);
			if (k < 0 || vs < 0)
				return fail(err, errlen, "loop %d: %c%c is not a vector",
					    l + 1, s[0], s[1]);
			f->term[f->nterm++] = (struct bkd_term){ .sign = sign, .vec = k, .loop = l,
				.row = 2 * l, .col = f->vec[k].col, .src = f->vec[k].src,
				.len = f->vec[k].len, .phi = f->vec[k].phi };
			deg[f->vec[k].from] -= sign;
			deg[f->vec[k].to] += sign;
			s += 2;
		}
		for (int p = 0; p < BKD_NPINS; p++)
			if (deg[p])
				return fail(err, errlen, "loop %d does not close at pin %c",
					    l + 1, pin_letter(p));
	}
	for (int n = 0; n < f->nterm; n++) {
		const struct bkd_term *t = &f->term[n];

		if (t->col >= 0)
			f->tbody.i[f->tbody.n++] = n;
		if (t->src == BKD_LEN_DV)
			f->tdv.i[f->tdv.n++] = n;
		else
			f->tdc.i[f->tdc.n++] = n;
		if (t->phi >= 0)
			f->tphi.i[f->tphi.n++] = n;
	}
	if (2 * BKD_NLOOP != f->nth)
		return fail(err, errlen, "%d constraints in %d angles",
			    2 * BKD_NLOOP, f->nth);
	return 0;
}

/* The outputs: a vector where one joins the pins, else a fixed offset on
 * the body that holds them (len and off: machine.c, from the pins). */
static int derive_outputs(const struct bkd_front_desc *d, struct bkd_front *f, char *err,
			  size_t errlen)
{
	for (int o = 0; o < 3; o++) {
		const char *s = d->output[o];
		struct bkd_output *out = &f->out[o];
		int who, sign;

		if (!s || !s[0] || !s[1])
			return fail(err, errlen, "needs three outputs");
		out->from = front_pin_index(s[0]);
		out->to = front_pin_index(s[1]);
		out->vec = find_vec(f, out->from, out->to, &sign);
		if (out->vec >= 0 && sign > 0 && f->vec[out->vec].src == BKD_LEN_DC &&
		    f->vec[out->vec].col >= 0) {
			out->col = f->vec[out->vec].col;
			continue;
		}
		who = holder(d, s[0], s[1]);
		if (who < 0)
			return fail(err, errlen, "output %s lies on no moving body",
				    s);
		out->vec = -1;
		for (int k = 0; k < f->nvec; k++)
			if (holder(d, pin_letter(f->vec[k].from), pin_letter(f->vec[k].to)) == who &&
			    f->vec[k].phi < 0)
				out->col = f->vec[k].col;
	}
	return 0;
}

/* The group of pin p in the union-find g. */
static int group_of(int g[BKD_NPINS], int p)
{
	while (g[p] != p)
		p = g[p];
	return p;
}

/* Add chord from-to on column col (its length and offset: machine.c). */
static int add_chord(struct bkd_front *f, int from, int to, int col, int g[BKD_NPINS])
{
	if (f->nchord == BKD_NCHORD)
		return -1;
	f->chord[f->nchord++] = (struct bkd_output){ .vec = -1, .col = col, .from = from, .to = to };
	g[group_of(g, to)] = group_of(g, from);
	return 0;
}

/*
 * The chords: where a body's vectors leave some of its pins unjoined to
 * its reference vector (the backhoe's boom: c-a and f-d), a fixed pin
 * pair joins them, an output where one does (a->f), else one from the
 * reference vector's first pin.
 */
static int derive_chords(const struct bkd_front_desc *d, struct bkd_front *f, char *err,
			 size_t errlen)
{
	for (int b = 0; b < BKD_NBODY && d->body[b].name; b++) {
		const char *pins = d->body[b].pins;
		int g[BKD_NPINS], col = -1, root;

		for (int p = 0; p < BKD_NPINS; p++)
			g[p] = p;
		for (int k = 0; k < f->nvec; k++)
			if (holder(d, pin_letter(f->vec[k].from), pin_letter(f->vec[k].to)) == b) {
				g[group_of(g, f->vec[k].to)] = group_of(g, f->vec[k].from);
				if (f->vec[k].phi < 0)
					col = f->vec[k].col;
			}
		root = f->vec[f->th_vec[col]].from;
		for (int o = 0; o < 3; o++) {
			const struct bkd_output *out = &f->out[o];

			if (out->vec < 0 && out->col == col && out->to != front_pin_index('t') &&
			    out->from != front_pin_index('t') &&
			    group_of(g, out->from) != group_of(g, out->to) &&
			    add_chord(f, out->from, out->to, col, g))
				return fail(err, errlen, "more than %d chords", BKD_NCHORD);
		}
		for (const char *q = pins; *q; q++) {
			int p = front_pin_index(*q);

			if (*q != 't' && group_of(g, p) != group_of(g, root) &&
			    add_chord(f, root, p, col, g))
				return fail(err, errlen, "more than %d chords", BKD_NCHORD);
		}
	}
	return 0;
}

/* Is vector k rigid (a fixed length)? */
static bool rigid(const struct bkd_front *f, int k)
{
	return f->vec[k].src == BKD_LEN_DC;
}

/*
 * How every pin of a state is placed from a: the house first, then the
 * bodies through their fixed vectors (never through a cylinder: the
 * pins then follow the bodies, as assembly places them), in passes over
 * the vectors in order.
 */
static int derive_placement(const struct bkd_front_desc *d, struct bkd_front *f, char *err,
			    size_t errlen)
{
	bool placed[BKD_NPINS] = { false };
	int more = 1;

	for (const char *h = d->house; *h; h++)
		f->house_pin[f->nhouse++] = front_pin_index(*h);
	placed[front_pin_index('a')] = true;
	for (int pass = 0; pass < 3; pass++) {
		more = 1;
		while (more) {
			more = 0;
			for (int k = 0; k < f->nvec; k++) {
				const struct bkd_vec *v = &f->vec[k];

				if (!rigid(f, k) || (pass == 0 && v->col >= 0) ||
				    placed[v->from] == placed[v->to])
					continue;
				f->place[f->nplace++] = (struct bkd_place){ (signed char)k,
					(signed char)placed[v->to], 0 };
				placed[v->from] = placed[v->to] = true;
				more = 1;
			}
			for (int k = 0; pass == 2 && !more && k < f->nchord; k++) {
				const struct bkd_output *c = &f->chord[k];

				if (placed[c->from] == placed[c->to])
					continue;
				f->place[f->nplace++] = (struct bkd_place){ (signed char)k,
					(signed char)placed[c->to], 1 };
				placed[c->from] = placed[c->to] = true;
				more = 1;
			}
		}
	}
	for (const char *s = d->pins; *s; s++)
		if (*s != 't' && !placed[front_pin_index(*s)])
			return fail(err, errlen, "pin %c hangs on no fixed vector",
				    *s);
	return 0;
}

/* The planner's state: what is placed and known so far. */
struct planner {
	const struct bkd_front *f;
	bool inverse;             /* cylinder lengths unknown, outputs' angles known */
	bool placed[BKD_NPINS];
	bool known[BKD_NTH];      /* columns of theta_v */
	bool closed[BKD_NDV];     /* cylinders whose length is used or taken */
	struct bkd_plan *plan;
	struct bkd_dyad *dyads;
	int *ndyad;
};

static int add_step(struct planner *s, struct bkd_step st)
{
	if (s->plan->nstep == BKD_NSTEP)
		return -1;
	s->plan->step[s->plan->nstep++] = st;
	return 0;
}

/* PLACE every pin that hangs on a placed pin by a fixed vector of a body
 * whose angle is known; 1 if any. */
static int place_rigid(struct planner *s)
{
	const struct bkd_front *f = s->f;
	int any = 0, more = 1;

	while (more) {
		more = 0;
		for (int k = 0; k < f->nvec; k++) {
			const struct bkd_vec *v = &f->vec[k];

			if (!rigid(f, k) || v->col < 0 || !s->known[v->col] ||
			    s->placed[v->from] == s->placed[v->to])
				continue;
			if (add_step(s, (struct bkd_step){ BKD_STEP_PLACE, 0, (signed char)k,
							    (signed char)s->placed[v->to], 0, 0 }))
				return -1;
			s->placed[v->from] = s->placed[v->to] = true;
			any = more = 1;
		}
		for (int k = 0; !more && k < f->nchord; k++) {
			const struct bkd_output *c = &f->chord[k];

			if (!s->known[c->col] || s->placed[c->from] == s->placed[c->to])
				continue;
			if (add_step(s, (struct bkd_step){ BKD_STEP_PLACE, 0, (signed char)k,
							    (signed char)s->placed[c->to], 1, 0 }))
				return -1;
			s->placed[c->from] = s->placed[c->to] = true;
			any = more = 1;
		}
	}
	return any;
}

/* The dyad placing pin x, if two vectors of bodies not yet known join it
 * to placed pins: the fixed one first (p), a cylinder second (q). */
static bool find_dyad(const struct planner *s, int x, struct bkd_dyad *dy)
{
	const struct bkd_front *f = s->f;
	int cand[2], n = 0;

	for (int pass = 0; pass < 2; pass++)
		for (int k = 0; k < f->nvec && n < 2; k++) {
			const struct bkd_vec *v = &f->vec[k];
			int other = v->from == x ? v->to : v->to == x ? v->from : -1;

			if (other < 0 || !s->placed[other] || v->col < 0 || s->known[v->col] ||
			    rigid(f, k) != (pass == 0) || (!rigid(f, k) && s->inverse) ||
			    (n == 1 && f->vec[cand[0]].col == v->col))
				continue;
			cand[n++] = k;
		}
	if (n < 2)
		return false;
	*dy = (struct bkd_dyad){ (signed char)x,
		(signed char)(f->vec[cand[0]].from == x ? f->vec[cand[0]].to : f->vec[cand[0]].from),
		(signed char)(f->vec[cand[1]].from == x ? f->vec[cand[1]].to : f->vec[cand[1]].from),
		(signed char)cand[0], (signed char)cand[1] };
	return true;
}

/* Add the first dyad any unplaced pin has; 1 if one, 0 if none. */
static int add_dyad(struct planner *s)
{
	const struct bkd_front *f = s->f;
	struct bkd_dyad dy;
	int idx = -1;

	for (int x = 0; x < BKD_NPINS; x++) {
		if (s->placed[x] || !find_dyad(s, x, &dy))
			continue;
		for (int i = 0; i < *s->ndyad; i++)
			if (!memcmp(&s->dyads[i], &dy, sizeof(dy)))
				idx = i;
		if (idx < 0) {
			if (*s->ndyad == BKD_NDYAD)
				return -1;
			idx = (*s->ndyad)++;
			s->dyads[idx] = dy;
		}
		if (add_step(s, (struct bkd_step){ BKD_STEP_DYAD, (signed char)idx, 0, 0, 0, 0 }))
			return -1;
		s->placed[x] = true;
		s->known[f->vec[dy.vp].col] = s->known[f->vec[dy.vq].col] = true;
		for (int c = 0; c < BKD_NDV; c++)
			if (f->cyl_vec[c] == dy.vp || f->cyl_vec[c] == dy.vq)
				s->closed[c] = true;
		return 1;
	}
	return 0;
}

/* CLOSE the cylinders whose pins are both placed; a length the assembly
 * measures but cannot use closes the search (-1 if there is none). */
static int close_cylinders(struct planner *s)
{
	const struct bkd_front *f = s->f;
	struct bkd_plan *pl = s->plan;

	for (int c = 0; c < BKD_NDV; c++) {
		const struct bkd_vec *v = &f->vec[f->cyl_vec[c]];

		if (s->closed[c] || !s->placed[v->from] || !s->placed[v->to])
			continue;
		if (!s->inverse) {
			if (pl->search < 0 || pl->search_end > 0)
				return -1;
			pl->search_cyl = c;
		}
		if (add_step(s, (struct bkd_step){ BKD_STEP_CLOSE, (signed char)c, 0, 0, 0, 0 }))
			return -1;
		if (!s->inverse)
			pl->search_end = pl->nstep;
		s->closed[c] = true;
		s->known[v->col] = true;
	}
	return 0;
}

/* The pins step st places, and the pins it needs. */
static void step_pins(const struct bkd_front *f, const struct bkd_dyad *dyads,
		      const struct bkd_step *st, int *out, int need[2])
{
	const struct bkd_vec *v = &f->vec[st->vec];

	need[0] = need[1] = -1;
	*out = -1;
	if (st->kind == BKD_STEP_PLACE) {
		int from = st->chord ? f->chord[st->vec].from : v->from;
		int to = st->chord ? f->chord[st->vec].to : v->to;

		*out = st->back ? from : to;
		need[0] = st->back ? to : from;
	} else if (st->kind == BKD_STEP_DYAD) {
		*out = dyads[st->i].x;
		need[0] = dyads[st->i].p;
		need[1] = dyads[st->i].q;
	} else {
		v = &f->vec[f->cyl_vec[st->i]];
		need[0] = v->from;
		need[1] = v->to;
	}
}

/* Keep in [0, search_end) only the steps the closing cylinder needs, so
 * that the search evaluates no more than it must; the others follow it. */
static void prune_search(const struct bkd_front *f, const struct bkd_dyad *dyads,
			 struct bkd_plan *pl)
{
	bool want[BKD_NPINS] = { false }, keep[BKD_NSTEP] = { false };
	struct bkd_step st[BKD_NSTEP];
	int n = 0;

	for (int i = pl->search_end - 1; i >= 0; i--) {
		int out, need[2];

		step_pins(f, dyads, &pl->step[i], &out, need);
		if (i == pl->search_end - 1 || (out >= 0 && want[out])) {
			keep[i] = true;
			for (int k = 0; k < 2; k++)
				if (need[k] >= 0)
					want[need[k]] = true;
		}
	}
	for (int pass = 0; pass < 2; pass++)
		for (int i = 0; i < pl->nstep; i++)
			if ((pass == 0) == (i < pl->search_end && keep[i]))
				st[n++] = pl->step[i];
	memcpy(pl->step, st, sizeof(st[0]) * (size_t)n);
	pl->search_end = 0;
	for (int i = 0; i < pl->nstep && i < BKD_NSTEP; i++)
		if (st[i].kind == BKD_STEP_CLOSE && st[i].i == pl->search_cyl) {
			pl->search_end = i + 1;
			break;
		}
}

/* Whether each dyad's second body's angle places a later pin (a caller
 * that wants no angles may then leave it out). */
static void mark_used_angles(const struct bkd_front *f, const struct bkd_dyad *dyads,
			     struct bkd_plan *pl)
{
	for (int i = 0; i < pl->nstep; i++) {
		struct bkd_step *st = &pl->step[i];
		int col;

		if (st->kind != BKD_STEP_DYAD)
			continue;
		col = f->vec[dyads[st->i].vq].col;
		st->vq_used = 0;
		for (int k = i + 1; k < pl->nstep; k++) {
			const struct bkd_step *sk = &pl->step[k];

			if (sk->kind == BKD_STEP_PLACE &&
			    (sk->chord ? f->chord[sk->vec].col : f->vec[sk->vec].col) == col)
				st->vq_used = 1;
		}
	}
}

/* The first body (in column order) with an unknown angle and a placed
 * pin: the angle to search. -1 if none. */
static int search_col(const struct planner *s)
{
	const struct bkd_front *f = s->f;

	for (int c = 0; c < f->nth; c++) {
		const struct bkd_vec *v = &f->vec[f->th_vec[c]];

		if (!s->known[c] && rigid(f, f->th_vec[c]) &&
		    (s->placed[v->from] || s->placed[v->to]))
			return c;
	}
	return -1;
}

static int front_plan(const struct bkd_front *f, bool inverse, struct bkd_plan *plan,
		      struct bkd_dyad *dyads, int *ndyad, char *err, size_t errlen)
{
	const struct bkd_front_desc *d = f->desc;
	struct planner s = { .f = f, .inverse = inverse, .plan = plan, .dyads = dyads,
			     .ndyad = ndyad };

	memset(plan, 0, sizeof(*plan));
	plan->search = plan->search_cyl = -1;
	for (const char *h = d->house; *h; h++)
		s.placed[front_pin_index(*h)] = true;
	if (inverse)
		for (int o = 0; o < 3; o++)
			s.known[f->out[o].col] = true;
	for (;;) {
		int rc = place_rigid(&s);

		if (rc >= 0 && close_cylinders(&s) == 0)
			rc = rc > 0 ? 1 : add_dyad(&s);
		else
			rc = -1;
		if (rc < 0)
			return fail(err, errlen, "the %s does not follow from the "
				    "description (over-determined or too many steps)",
				    inverse ? "inverse" : "assembly");
		if (rc > 0)
			continue;
		if (inverse || plan->search >= 0 || (plan->search = search_col(&s)) < 0)
			break;
		s.known[plan->search] = true;
	}
	for (const char *p = d->pins; *p; p++)
		if (*p != 't' && !s.placed[front_pin_index(*p)])
			return fail(err, errlen, "the %s cannot place pin %c (more than "
				    "one angle to search)", inverse ? "inverse" : "assembly",
				    *p);
	for (int c = 0; c < BKD_NDV; c++)
		if (!s.closed[c])
			return fail(err, errlen, "the %s leaves the %s cylinder open",
				    inverse ? "inverse" : "assembly", c == 0 ? "boom" :
				    c == 1 ? "stick" : "bucket");
	if (plan->search >= 0 && plan->search_cyl < 0)
		return fail(err, errlen, "nothing closes the searched angle");
	if (plan->search >= 0)
		prune_search(f, dyads, plan);
	mark_used_angles(f, dyads, plan);
	return 0;
}

int front_derive(const struct bkd_front_desc *d, struct bkd_front *f, char *err, size_t errlen)
{
	memset(f, 0, sizeof(*f));
	f->desc = d;
	if (derive_vectors(d, f, err, errlen) || derive_loops(d, f, err, errlen) ||
	    derive_outputs(d, f, err, errlen) || derive_chords(d, f, err, errlen) ||
	    derive_placement(d, f, err, errlen))
		return -1;
	f->ndyad = 0;
	if (front_plan(f, false, &f->plan, f->dyad, &f->ndyad, err, errlen))
		return -1;
	f->nclosure = f->ndyad;
	return front_plan(f, true, &f->inverse, f->dyad, &f->ndyad, err, errlen);
}
