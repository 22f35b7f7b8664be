/* SPDX-License-Identifier: MIT */
/*
 * bucketd-calibrate - fit a machine's pins and cylinder sensor zeros to a
 * survey of still poses (bucketd-calibrate(1), docs/calibration.md):
 *
 *   bucketd-calibrate -c NOMINAL.ini --log POSES.log --survey SURVEY.csv -o CALIBRATED.ini
 *
 * The shell around calibrate.c: it reads the nominal configuration, the
 * candump log of the session (each pose's strokes: the mean of every
 * healthy sensor frame in its still window, read through the
 * configuration's [inputs] as the daemon reads them when it has one) and
 * the survey, refuses what
 * cannot give a sound fit, prints the report and writes the calibrated
 * configuration as the nominal file's text with only the fitted values
 * replaced.
 */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bucketd/calibrate.h"
#include "bucketd/candump.h"
#include "bucketd/config.h"
#include "bucketd/frames.h"
#include "bucketd/geomcov.h"
#include "bucketd/inputs.h"

#define PROG "bucketd-calibrate"
#define POSE_NAME_MAX 32
#define CSV_HEADER "pose,start,end,point,x,y"
#define CONFIG_MAX (64 * 1024)
/* Side of the stroke grid the accuracy prediction uses. */
#define PREDICT_GRID 5
/* First words of the comment line this tool writes above `calibrated`. */
#define STAMP "; calibrated by " PROG

static const char pin_names[] = BKD_CAL_PIN_LETTERS;

struct opts {
	const char *config, *log, *survey, *out, *note;
	double survey_sd, pin_tol, zero_tol, still, blunder, min_spread;
	int min_poses;
};

/* One still window of the log and what the sensors said in it. */
struct window {
	char name[POSE_NAME_MAX];
	uint64_t start, end;              /* us */
	int n[BKD_CYL_COUNT];             /* healthy frames */
	double sum[BKD_CYL_COUNT], lo[BKD_CYL_COUNT], hi[BKD_CYL_COUNT];
	uint64_t first[BKD_CYL_COUNT], last[BKD_CYL_COUNT], gap[BKD_CYL_COUNT];
};

static struct window win[BKD_CAL_MAX_POSES];
static struct bkd_cal_problem pb;
static struct bkd_cal_result res;
/* the fit's covariance in TipSigma's terms ([machine] geometry_cov) */
static double geom[BKD_GEOM_NCOV];

static void usage(FILE *to)
{
	fprintf(to,
		"usage: " PROG " -c NOMINAL.ini --log POSES.log --survey SURVEY.csv -o CALIBRATED.ini\n"
		"                         [options]\n"
		"Fit the pins and the cylinders' retracted lengths (sensor zeros) of NOMINAL.ini\n"
		"to tooth-tip (and pin) positions surveyed at still poses, and write them as a\n"
		"calibrated configuration.\n"
		"\n"
		"  -c, --config FILE        the nominal configuration (start and prior)\n"
		"  -l, --log FILE           candump -l log of the survey session (the sensor\n"
		"                           frames as NOMINAL.ini's [inputs] maps them, else\n"
		"                           bucketd's own)\n"
		"  -s, --survey FILE        survey CSV: " CSV_HEADER "\n"
		"                           (start, end: the pose's still window in the log's\n"
		"                           seconds; point t or a..l; x, y in m, frame of [pins])\n"
		"  -o, --output FILE        the calibrated configuration to write\n"
		"      --survey-sd M        standard deviation of a surveyed coordinate (0.002)\n"
		"      --pin-tolerance M    prior standard deviation of a pin coordinate (0.005)\n"
		"      --zero-tolerance M   prior standard deviation of a sensor zero (0.005)\n"
		"      --still M            largest stroke change within a window (0.003)\n"
		"      --blunder K          refuse a point whose standardised residual is\n"
		"                           above K (4)\n"
		"      --min-poses N        fewer poses are refused (10)\n"
		"      --min-spread F       each cylinder's poses must span this fraction of\n"
		"                           its stroke (0.4)\n"
		"      --note TEXT          added to the comment line of the output (a date)\n"
		"  -h, --help               this text\n"
		"\n"
		"The report (each point's residual, the RMS, each parameter with its standard\n"
		"deviation, the parameters the survey cannot determine, the predicted tip\n"
		"accuracy over the poses' range) goes to standard output.\n"
		"Exit status: 0 calibrated, 1 refused or failed (the reason on standard error),\n"
		"2 usage.\n");
}

static int fail(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static int fail(const char *fmt, ...)
{
	va_list ap;

	fputs(PROG ": ", stderr);
	va_start(ap, fmt);
	vfprintf(stderr, fmt, ap);
	va_end(ap);
	fputc('\n', stderr);
	return 1;
}

static int number(const char *name, const char *s, double *out)
{
	char *end;

	errno = 0;
	*out = strtod(s, &end);
	if (errno || end == s || *end || !isfinite(*out) || *out <= 0.0) {
		fprintf(stderr, PROG ": --%s: expected a number above 0, got '%s'\n", name, s);
		return -1;
	}
	return 0;
}

static char *read_file(const char *path, size_t max)
{
	FILE *f = fopen(path, "rb");
	char *buf;
	size_t n;

	if (!f) {
		fail("%s: %s", path, strerror(errno));
		return NULL;
	}
	buf = malloc(max + 1);
	if (!buf) {
		fclose(f);
		fail("out of memory");
		return NULL;
	}
	n = fread(buf, 1, max + 1, f);
	fclose(f);
	if (n > max) {
		free(buf);
		fail("%s: larger than %zu bytes", path, max);
		return NULL;
	}
	buf[n] = '\0';
	return buf;
}

/* ---------------------------------------------------------------- survey */

static int pose_index(const char *name, int *npose)
{
	for (int i = 0; i < *npose; i++)
		if (strcmp(win[i].name, name) == 0)
			return i;
	if (*npose >= BKD_CAL_MAX_POSES)
		return -1;
	snprintf(win[*npose].name, sizeof(win[0].name), "%s", name);
	return (*npose)++;
}

static int seconds_us(const char *s, uint64_t *out)
{
	char *end;
	double v;

	errno = 0;
	v = strtod(s, &end);
	if (errno || end == s || *end || !isfinite(v) || v < 0.0 || v > 1e11)
		return -1;
	*out = (uint64_t)llround(v * 1e6);
	return 0;
}

/* One data row of the survey (its fields split at the commas, line
 * being the file's line number) into pb and win; 0, or 1 after fail(). */
static int survey_row(const struct opts *o, int lineno, char *row)
{
	char *field[6], *save = NULL, *e1, *e2;
	int nf = 0, pi;
	uint64_t start, end;
	struct bkd_cal_point *q;
	const char *at;

	for (char *t = strtok_r(row, ",", &save); t && nf < 6; t = strtok_r(NULL, ",", &save))
		field[nf++] = t;
	if (nf != 6 || strtok_r(NULL, ",", &save))
		return fail("%s:%d: expected 6 fields (%s)", o->survey, lineno, CSV_HEADER);
	if (strlen(field[0]) == 0 || strlen(field[0]) >= POSE_NAME_MAX)
		return fail("%s:%d: pose name empty or longer than %d", o->survey, lineno,
			    POSE_NAME_MAX - 1);
	if (seconds_us(field[1], &start) || seconds_us(field[2], &end) || end <= start)
		return fail("%s:%d: pose %s: start and end must be times in s, end after start",
			    o->survey, lineno, field[0]);
	at = strlen(field[3]) == 1 ? strchr(pin_names + 1, field[3][0]) : NULL;
	if (!at || field[3][0] == '\0')
		return fail("%s:%d: pose %s: point '%s': expected t or a pin b..l (a is the origin)",
			    o->survey, lineno, field[0], field[3]);
	pi = pose_index(field[0], &pb.npose);
	if (pi < 0)
		return fail("%s:%d: more than %d poses", o->survey, lineno, BKD_CAL_MAX_POSES);
	if (win[pi].end == 0) {
		win[pi].start = start;
		win[pi].end = end;
	} else if (win[pi].start != start || win[pi].end != end) {
		return fail("%s:%d: pose %s: a window other than on its first row", o->survey,
			    lineno, field[0]);
	}
	if (pb.npoint >= BKD_CAL_MAX_POINTS)
		return fail("%s:%d: more than %d points", o->survey, lineno, BKD_CAL_MAX_POINTS);
	q = &pb.point[pb.npoint++];
	q->pose = pi;
	q->pin = (enum bkd_pin)(at - pin_names);
	errno = 0;
	q->x = strtod(field[4], &e1);
	q->y = strtod(field[5], &e2);
	if (errno || e1 == field[4] || *e1 || e2 == field[5] || *e2 ||
	    !isfinite(q->x) || !isfinite(q->y))
		return fail("%s:%d: pose %s: x, y must be numbers (m)", o->survey, lineno, field[0]);
	return 0;
}

static int read_survey(const struct opts *o)
{
	FILE *f = fopen(o->survey, "r");
	char *line = NULL;
	size_t cap = 0;
	int lineno = 0, rc = 1;
	bool header = false;

	if (!f)
		return fail("%s: %s", o->survey, strerror(errno));
	pb.npose = pb.npoint = 0;
	while (getline(&line, &cap, f) >= 0) {
		lineno++;
		line[strcspn(line, "\r\n")] = '\0';
		if (line[0] == '\0' || line[0] == '#')
			continue;
		if (!header) {
			if (strcmp(line, CSV_HEADER) != 0) {
				fail("%s:%d: expected the header '%s'", o->survey, lineno, CSV_HEADER);
				goto out;
			}
			header = true;
			continue;
		}
		if (survey_row(o, lineno, line) != 0)
			goto out;
	}
	if (!header)
		fail("%s: empty: expected the header '%s'", o->survey, CSV_HEADER);
	else
		rc = 0;
out:
	free(line);
	fclose(f);
	return rc;
}

/* ---------------------------------------------------------------- log */

static void take(struct window *w, int c, uint64_t t, double v)
{
	if (w->n[c] == 0) {
		w->lo[c] = w->hi[c] = v;
		w->first[c] = t;
	} else {
		if (t - w->last[c] > w->gap[c])
			w->gap[c] = t - w->last[c];
		w->lo[c] = fmin(w->lo[c], v);
		w->hi[c] = fmax(w->hi[c], v);
	}
	w->last[c] = t;
	w->sum[c] += v;
	w->n[c]++;
}

/*
 * The strokes frame f carries (have[c], stroke[c] in m), only healthy,
 * decodable samples within the stroke: under the configuration's [inputs]
 * as the daemon maps them (inputs_read_stroke()), else bucketd's own
 * cylinder frames. Whether it carries any.
 */
static bool strokes_of(const struct bkd_frame *f, bool have[], double stroke[])
{
	struct bkd_decoded d;
	enum bkd_msg msg;
	bool any = false;

	for (int c = 0; c < BKD_CYL_COUNT; c++) {
		have[c] = false;
		if (pb.nominal.inputs.present) {
			have[c] = inputs_matches(&pb.nominal.inputs.in[c], f) &&
				  inputs_read_stroke(&pb.nominal, (enum bkd_cyl)c, f, &stroke[c]) < 0;
		} else {
			msg = frames_lookup(f->id, f->extended);
			have[c] = frames_cylinder_msg((enum bkd_cyl)c) == msg &&
				  frames_decode(f, &d, NULL, 0) == 0 && d.u.cylinder.status == 0 &&
				  d.u.cylinder.stroke >= 0.0 &&
				  d.u.cylinder.stroke <= pb.nominal.stroke[c];
			stroke[c] = have[c] ? d.u.cylinder.stroke : 0.0;
		}
		any |= have[c];
	}
	return any;
}

static int read_log(const struct opts *o)
{
	FILE *f = fopen(o->log, "r");
	char *line = NULL;
	size_t cap = 0;
	unsigned long lineno = 0;

	if (!f)
		return fail("%s: %s", o->log, strerror(errno));
	while (getline(&line, &cap, f) >= 0) {
		struct bkd_candump_line l;
		bool have[BKD_CYL_COUNT];
		double stroke[BKD_CYL_COUNT];
		char err[160];

		lineno++;
		switch (candump_parse_line(line, &l, err, sizeof(err))) {
		case BKD_CANDUMP_BLANK:
			continue;
		case BKD_CANDUMP_BAD:
			free(line);
			fclose(f);
			return fail("%s:%lu: %s", o->log, lineno, err);
		default:
			break;
		}
		if (l.sf.f.error || l.sf.f.rtr || !strokes_of(&l.sf.f, have, stroke))
			continue;
		for (int i = 0; i < pb.npose; i++)
			for (int c = 0; c < BKD_CYL_COUNT; c++)
				if (have[c] && l.sf.t_us >= win[i].start && l.sf.t_us <= win[i].end)
					take(&win[i], c, l.sf.t_us, stroke[c]);
	}
	free(line);
	fclose(f);
	return 0;
}

/* The windows' coverage and stillness; each pose's strokes into pb. */
static int judge_windows(const struct opts *o)
{
	uint64_t gap_max = (uint64_t)llround(pb.nominal.stale_after_s * 1e6);

	for (int i = 0; i < pb.npose; i++) {
		struct window *w = &win[i];

		for (int c = 0; c < BKD_CYL_COUNT; c++) {
			const char *cyl = calib_cyl_name((enum bkd_cyl)c);

			if (w->n[c] == 0)
				return fail("pose %s: no healthy %s cylinder frame in its window "
					    "%.6f..%.6f s of %s", w->name, cyl, w->start / 1e6,
					    w->end / 1e6, o->log);
			if (w->first[c] - w->start > gap_max || w->end - w->last[c] > gap_max ||
			    w->gap[c] > gap_max)
				return fail("pose %s: the %s cylinder's frames do not cover its "
					    "window %.6f..%.6f s of %s (frames %.6f..%.6f s, longest "
					    "gap %.3f s; stale_after is %.3f s)", w->name, cyl,
					    w->start / 1e6, w->end / 1e6, o->log, w->first[c] / 1e6,
					    w->last[c] / 1e6, w->gap[c] / 1e6,
					    pb.nominal.stale_after_s);
			if (w->hi[c] - w->lo[c] > o->still)
				return fail("pose %s: the machine was not still: the %s stroke "
					    "moved %.1f mm within its window %.6f..%.6f s "
					    "(--still %.1f mm)", w->name, cyl,
					    1e3 * (w->hi[c] - w->lo[c]), w->start / 1e6,
					    w->end / 1e6, 1e3 * o->still);
			pb.stroke[i][c] = w->sum[c] / w->n[c];
		}
	}
	return 0;
}

/* ---------------------------------------------------------------- report */

/* The box of strokes the poses span. */
static void pose_box(double lo[BKD_CYL_COUNT], double hi[BKD_CYL_COUNT])
{
	for (int c = 0; c < BKD_CYL_COUNT; c++) {
		lo[c] = HUGE_VAL;
		hi[c] = -HUGE_VAL;
		for (int i = 0; i < pb.npose; i++) {
			lo[c] = fmin(lo[c], pb.stroke[i][c]);
			hi[c] = fmax(hi[c], pb.stroke[i][c]);
		}
	}
}

static void report(const struct opts *o)
{
	double lo[BKD_CYL_COUNT], hi[BKD_CYL_COUNT], prms, pmax;
	char name[32];
	int used, nund = 0;

	printf(PROG ": %s: %d poses, %d points; survey sd %.1f mm, prior sd: pins %.1f mm, "
	       "sensor zeros %.1f mm\n", o->config, pb.npose, pb.npoint, 1e3 * pb.survey_sd,
	       1e3 * pb.pin_tol, 1e3 * pb.zero_tol);
	printf("\nresiduals, model - survey:\n  %-12s %5s %8s %8s %8s %8s\n", "pose", "point",
	       "dx mm", "dy mm", "|r| mm", "std");
	for (int i = 0; i < pb.npoint; i++)
		printf("  %-12s %5c %8.2f %8.2f %8.2f %8.2f\n", win[pb.point[i].pose].name,
		       pin_names[pb.point[i].pin], 1e3 * res.resid[i][0], 1e3 * res.resid[i][1],
		       1e3 * hypot(res.resid[i][0], res.resid[i][1]), res.std_resid[i]);
	printf("RMS %.2f mm over %d points; variance factor %.2f (about 1 when --survey-sd "
	       "is right); %d iterations\n", 1e3 * res.rms, pb.npoint, res.variance_factor,
	       res.iterations);
	printf("\nparameters, nominal -> fitted (change), posterior sd / prior sd:\n");
	for (int j = 0; j < BKD_CAL_NPAR; j++) {
		bool und = res.sd[j] > BKD_CAL_UNDETERMINED * res.prior_sd[j];

		if (!calib_par_used(&pb.nominal, j))
			continue;
		nund += und;
		printf("  %-17s %9.4f -> %9.4f m (%+6.1f mm)  sd %5.1f / %4.1f mm%s\n",
		       calib_par_name(j, name, sizeof(name)), res.nominal[j], res.par[j],
		       1e3 * (res.par[j] - res.nominal[j]), 1e3 * res.sd[j],
		       1e3 * res.prior_sd[j], und ? "  not determined" : "");
	}
	printf("\nnot determined by this survey (sd above %.0f %% of the prior's; the prior "
	       "keeps them near nominal):", 100.0 * BKD_CAL_UNDETERMINED);
	for (int j = 0; j < BKD_CAL_NPAR; j++)
		if (calib_par_used(&pb.nominal, j) &&
		    res.sd[j] > BKD_CAL_UNDETERMINED * res.prior_sd[j])
			printf(" %s", calib_par_name(j, name, sizeof(name)));
	printf("%s\n", nund ? "" : " none");
	pose_box(lo, hi);
	if (calib_predict(&res, lo, hi, PREDICT_GRID, &prms, &pmax, &used) == 0)
		printf("\npredicted tip accuracy over the poses' range (strokes boom %.3f..%.3f, "
		       "stick %.3f..%.3f, bucket %.3f..%.3f m; %d of %d grid points assemble): "
		       "sd %.2f mm RMS, %.2f mm at most\n", lo[0], hi[0], lo[1], hi[1], lo[2],
		       hi[2], used, PREDICT_GRID * PREDICT_GRID * PREDICT_GRID, 1e3 * prms,
		       1e3 * pmax);
	else
		printf("\npredicted tip accuracy: no grid point of the poses' range assembles\n");
}

/* ---------------------------------------------------------------- output */

/* The key of an INI line "  key = value ; comment", or 0 length. */
static size_t key_of(const char *s, const char **key)
{
	const char *eq = strchr(s, '=');
	const char *end;

	while (*s == ' ' || *s == '\t')
		s++;
	if (!eq || *s == ';' || *s == '#' || *s == '[')
		return 0;
	end = eq;
	while (end > s && (end[-1] == ' ' || end[-1] == '\t'))
		end--;
	*key = s;
	return (size_t)(end - s);
}

/* Write line (without its '\n') with its value replaced by value. */
static void put_value(FILE *f, const char *line, size_t len, const char *value)
{
	const char *v = strchr(line, '=') + 1, *e;

	while (*v == ' ' || *v == '\t')
		v++;
	e = v + strcspn(v, ";#\r\n");
	while (e > v && (e[-1] == ' ' || e[-1] == '\t'))
		e--;
	fwrite(line, 1, (size_t)(v - line), f);
	fputs(value, f);
	fwrite(e, 1, len - (size_t)(e - line), f);
	fputc('\n', f);
}

static void stamp(FILE *f, const struct opts *o)
{
	fprintf(f, STAMP " from %d poses of %s and %s, tip RMS residual %.1f mm%s%s\n",
		pb.npose, o->log, o->survey, 1e3 * res.rms, o->note ? "; " : "",
		o->note ? o->note : "");
	fputs("calibrated = yes\n", f);
	fputs("geometry_cov = ", f);
	for (int i = 0; i < BKD_GEOM_NCOV; i++)
		fprintf(f, "%.4e%s", geom[i], i + 1 < BKD_GEOM_NCOV ? ", " : "\n");
}

static bool is_key(const char *key, size_t kl, const char *want)
{
	return kl && kl == strlen(want) && strncmp(key, want, kl) == 0;
}

/*
 * The next line of the text at *p (its length in *len, without the '\n'),
 * *p moved past it, sec set to the section a header line opens. NULL at
 * the end.
 */
static const char *next_line(const char **p, size_t *len, char sec[32])
{
	const char *line = *p, *eol = strchr(line, '\n'), *s = line;

	if (!*line)
		return NULL;
	*len = eol ? (size_t)(eol - line) : strlen(line);
	*p = line + *len + (eol ? 1 : 0);
	while (*s == ' ' || *s == '\t')
		s++;
	if (*s == '[') {
		sec[0] = '\0';
		sscanf(s, "[%31[^]]", sec);
	}
	return line;
}

/* Whether [machine] of the text has a `calibrated` key. */
static bool has_calibrated(const char *text)
{
	char sec[32] = "";
	const char *line, *key;
	size_t len;

	while ((line = next_line(&text, &len, sec))) {
		size_t kl = key_of(line, &key);

		if (strcmp(sec, "machine") == 0 && is_key(key, kl, "calibrated"))
			return true;
	}
	return false;
}

/*
 * The nominal text line by line: the fitted values replaced, comments and
 * order kept; in [machine] `calibrated = yes` with a comment line, where
 * an existing `calibrated` key was, else after `name` (an earlier
 * calibration's comment line dropped).
 */
static int write_config(const struct opts *o, const char *text)
{
	FILE *f = fopen(o->out, "w");
	char sec[32] = "", prev[32] = "", value[96], want[32];
	const char *p = text, *line;
	bool stamped = false, in_place = has_calibrated(text);
	size_t len;

	if (!f)
		return fail("%s: %s", o->out, strerror(errno));
	while ((line = next_line(&p, &len, sec))) {
		const char *key = NULL, *s = line;
		size_t kl = key_of(line, &key);
		bool machine = strcmp(sec, "machine") == 0, done = false;

		if (strcmp(prev, "machine") == 0 && !machine && !stamped) {
			stamp(f, o); /* a [machine] without `name` */
			stamped = true;
		}
		snprintf(prev, sizeof(prev), "%s", sec);
		while (*s == ' ' || *s == '\t')
			s++;
		if (strncmp(s, STAMP, strlen(STAMP)) == 0)
			continue;
		if (machine && is_key(key, kl, "geometry_cov"))
			continue; /* an earlier calibration's: the stamp writes this one's */
		if (machine && is_key(key, kl, "calibrated")) {
			if (!stamped)
				stamp(f, o);
			stamped = true;
			continue;
		}
		if (kl == 1 && strcmp(sec, "pins") == 0 && key[0] != 'a' &&
		    strchr(pin_names, key[0])) {
			int pin = (int)(strchr(pin_names, key[0]) - pin_names);

			snprintf(value, sizeof(value), "%.5f, %.5f", res.fitted.pin[pin][0],
				 res.fitted.pin[pin][1]);
			put_value(f, line, len, value);
			done = true;
		}
		for (int c = 0; kl && c < BKD_CYL_COUNT && strcmp(sec, "cylinders") == 0; c++) {
			calib_par_name(calib_zero_par((enum bkd_cyl)c), want, sizeof(want));
			if (is_key(key, kl, want)) {
				snprintf(value, sizeof(value), "%.5f", res.fitted.retracted[c]);
				put_value(f, line, len, value);
				done = true;
			}
		}
		if (!done) {
			fwrite(line, 1, len, f);
			fputc('\n', f);
		}
		if (machine && is_key(key, kl, "name") && !in_place && !stamped) {
			stamp(f, o);
			stamped = true;
		}
	}
	if (!stamped)
		stamp(f, o);
	if (ferror(f) | (fclose(f) != 0))
		return fail("%s: write error", o->out);
	return 0;
}

/* The command line into o: 0, -1 to exit 0 (--help), else the exit
 * status (2: usage, 1: a bad --note). */
static int parse_args(int argc, char **argv, struct opts *o)
{
	enum { O_SD = 256, O_PIN, O_ZERO, O_STILL, O_BLUNDER, O_MINP, O_SPREAD, O_NOTE };
	static const struct option longopts[] = {
		{ "config", required_argument, NULL, 'c' },
		{ "log", required_argument, NULL, 'l' },
		{ "survey", required_argument, NULL, 's' },
		{ "output", required_argument, NULL, 'o' },
		{ "survey-sd", required_argument, NULL, O_SD },
		{ "pin-tolerance", required_argument, NULL, O_PIN },
		{ "zero-tolerance", required_argument, NULL, O_ZERO },
		{ "still", required_argument, NULL, O_STILL },
		{ "blunder", required_argument, NULL, O_BLUNDER },
		{ "min-poses", required_argument, NULL, O_MINP },
		{ "min-spread", required_argument, NULL, O_SPREAD },
		{ "note", required_argument, NULL, O_NOTE },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	double v;
	int c;

	while ((c = getopt_long(argc, argv, "c:l:s:o:h", longopts, NULL)) != -1) {
		switch (c) {
		case 'c': o->config = optarg; break;
		case 'l': o->log = optarg; break;
		case 's': o->survey = optarg; break;
		case 'o': o->out = optarg; break;
		case O_NOTE: o->note = optarg; break;
		case O_SD: if (number("survey-sd", optarg, &o->survey_sd)) return 2; break;
		case O_PIN: if (number("pin-tolerance", optarg, &o->pin_tol)) return 2; break;
		case O_ZERO: if (number("zero-tolerance", optarg, &o->zero_tol)) return 2; break;
		case O_STILL: if (number("still", optarg, &o->still)) return 2; break;
		case O_BLUNDER: if (number("blunder", optarg, &o->blunder)) return 2; break;
		case O_SPREAD:
			if (number("min-spread", optarg, &o->min_spread) || o->min_spread > 1.0) {
				fprintf(stderr, PROG ": --min-spread: a fraction in (0, 1]\n");
				return 2;
			}
			break;
		case O_MINP:
			if (number("min-poses", optarg, &v) || v != floor(v) || v > BKD_CAL_MAX_POSES) {
				fprintf(stderr, PROG ": --min-poses: an integer 1..%d\n",
					BKD_CAL_MAX_POSES);
				return 2;
			}
			o->min_poses = (int)v;
			break;
		case 'h':
			usage(stdout);
			return -1;
		default:
			usage(stderr);
			return 2;
		}
	}
	if (optind < argc || !o->config || !o->log || !o->survey || !o->out) {
		fprintf(stderr, PROG ": -c, --log, --survey and -o are required\n");
		usage(stderr);
		return 2;
	}
	if (o->note && strchr(o->note, '\n'))
		return fail("--note: one line");
	return 0;
}

/*
 * geom from the fit's covariance over the box lo..hi, scaled by the
 * variance factor where it is above 1: a survey worse than --survey-sd
 * stated (and not so bad that a blunder was refused) widens what the file
 * says, never narrows it. -1 if no pose of the box assembles.
 */
static int fit_geometry(const double lo[BKD_CYL_COUNT], const double hi[BKD_CYL_COUNT])
{
	static double cov[BKD_CAL_NPAR * BKD_CAL_NPAR];
	double k = fmax(1.0, res.variance_factor);

	for (int i = 0; i < BKD_CAL_NPAR * BKD_CAL_NPAR; i++)
		cov[i] = k * res.cov[i];
	return geomcov_of(&res.fitted, cov, lo, hi, PREDICT_GRID, geom) < 0 ? -1 : 0;
}

/* Fit the survey of o on the configuration whose text is text, refuse a
 * blunder or an invalid result, write the calibrated file; the exit status. */
static int calibrate(const struct opts *o, const char *text)
{
	char err[BKD_ERR_MAX];
	double lo[BKD_CYL_COUNT], hi[BKD_CYL_COUNT];
	int worst;

	/* config_load(), not config_parse(): it reads [inputs]' DBC too. */
	if (config_load(o->config, &pb.nominal, err, sizeof(err)) != 0)
		return fail("%s", err);
	pb.survey_sd = o->survey_sd;
	pb.pin_tol = o->pin_tol;
	pb.zero_tol = o->zero_tol;
	pb.min_poses = o->min_poses;
	pb.min_spread = o->min_spread;
	if (read_survey(o) || read_log(o) || judge_windows(o))
		return 1;
	if (calib_fit(&pb, &res, err, sizeof(err)) != 0)
		return res.bad_pose >= 0 ? fail("pose %s: %s", win[res.bad_pose].name, err)
					 : fail("%s", err);
	report(o);
	worst = res.worst;
	if (pb.npoint && res.std_resid[worst] > o->blunder)
		return fail("pose %s, point %c: residual %.1f mm is %.1f standard deviations: a "
			    "blunder; survey pose %s again or leave its row out (--blunder %g)",
			    win[pb.point[worst].pose].name, pin_names[pb.point[worst].pin],
			    1e3 * hypot(res.resid[worst][0], res.resid[worst][1]),
			    res.std_resid[worst], win[pb.point[worst].pose].name, o->blunder);
	if (config_validate(&res.fitted, err, sizeof(err)) != 0)
		return fail("the fitted configuration is not valid: %s", err);
	pose_box(lo, hi);
	if (fit_geometry(lo, hi))
		return fail("the fit's covariance: no pose of the poses' box assembles");
	if (write_config(o, text))
		return 1;
	printf("wrote %s\n", o->out);
	return 0;
}

int main(int argc, char **argv)
{
	struct opts o = { .survey_sd = 0.002, .pin_tol = 0.005, .zero_tol = 0.005,
			  .still = 0.003, .blunder = 4.0, .min_poses = 10, .min_spread = 0.4 };
	char *text;
	int rc = parse_args(argc, argv, &o);

	if (rc != 0)
		return rc < 0 ? 0 : rc;
	text = read_file(o.config, CONFIG_MAX);
	if (!text)
		return 1;
	rc = calibrate(&o, text);
	free(text);
	return rc;
}
