// SPDX-License-Identifier: MIT
/*
 * fuzz_candump.c - the candump -l and -ta log reader (candump.h) on
 * arbitrary text.
 *
 * Replay mode reads logs that come from anywhere (a field recorder, a
 * converted ASC file, a truncated copy), so every line must parse or be
 * refused with a reason; nothing in a line may crash the reader.
 *
 * Properties:
 *   - candump_parse_line() returns FRAME, BLANK or BAD; BAD has a reason;
 *   - a FRAME is well formed: len <= 8, the id fits its width, a CAN FD
 *     frame is neither remote nor an error frame, the interface name is
 *     1..15 characters;
 *   - format then parse gives the same frame, time and interface back, and
 *     formatting that again gives the same text (a replay's output is
 *     itself a valid replay input);
 *   - the formatters fit any buffer (snprintf semantics) and never write
 *     past it;
 *   - candump_parse_frame() consumes no more than the string holds.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "bucketd/candump.h"
#include "fuzz_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void check_frame(const struct bkd_frame *f, const char *where)
{
	FUZZ_CHECK(f->len <= 8, "%s: len %u", where, f->len);
	FUZZ_CHECK(!f->fd || (!f->rtr && !f->error), "%s: CAN FD and remote or error", where);
	if (!f->error)
		FUZZ_CHECK(f->id <= (f->extended ? 0x1fffffffu : 0x7ffu), "%s: id 0x%x does not fit",
			   where, f->id);
}

/* Every buffer size from 0 up, each allocated to the byte. */
static void check_format_sizes(const struct bkd_stamped_frame *sf, const char *ifname)
{
	char full[BKD_CANDUMP_LINE_MAX];
	int want = candump_format_line(sf, ifname, full, sizeof(full));

	FUZZ_CHECK(want > 0 && want < BKD_CANDUMP_LINE_MAX, "format_line gave %d", want);
	for (size_t n = 0; n <= (size_t)want + 1; n++) {
		char *buf = malloc(n ? n : 1);
		int got;

		if (!buf)
			return;
		got = candump_format_line(sf, ifname, buf, n);
		FUZZ_CHECK(got == want, "format_line into %zu bytes gave %d, not %d", n, got, want);
		if (n > 0) {
			FUZZ_CHECK(memchr(buf, '\0', n) != NULL, "format_line left %zu bytes unterminated", n);
			FUZZ_CHECK(strncmp(buf, full, n - 1) == 0, "truncated line is not a prefix");
		}
		got = candump_format_frame(&sf->f, buf, n);
		FUZZ_CHECK(got > 0, "format_frame gave %d", got);
		if (n > 0)
			FUZZ_CHECK(memchr(buf, '\0', n) != NULL, "format_frame left %zu bytes unterminated", n);
		free(buf);
	}
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	char *line = malloc(size + 1);
	struct bkd_candump_line a, b;
	struct bkd_frame f;
	char err[BKD_ERR_MAX], text[BKD_CANDUMP_LINE_MAX], text2[BKD_CANDUMP_LINE_MAX];
	enum bkd_candump_kind kind;
	size_t ifn;
	int n;

	if (!line)
		return 0;
	memcpy(line, data, size);
	line[size] = '\0';

	/* The frame parser alone, as the inspection tool uses it. */
	memset(&f, 0, sizeof(f));
	n = candump_parse_frame(line, &f, err, sizeof(err));
	FUZZ_CHECK(n == -1 || (n > 0 && (size_t)n <= strlen(line)),
		   "parse_frame consumed %d of %zu", n, strlen(line));
	if (n > 0)
		check_frame(&f, "parse_frame");

	memset(&a, 0, sizeof(a));
	memset(err, 'x', sizeof(err));
	kind = candump_parse_line(line, &a, err, sizeof(err));
	FUZZ_CHECK(kind == BKD_CANDUMP_BAD || kind == BKD_CANDUMP_FRAME || kind == BKD_CANDUMP_BLANK,
		   "parse_line returned %d", kind);
	if (kind == BKD_CANDUMP_BAD)
		FUZZ_CHECK(memchr(err, '\0', sizeof(err)) != NULL && err[0] != '\0',
			   "BAD without a terminated reason");
	if (kind != BKD_CANDUMP_FRAME) {
		free(line);
		return 0;
	}

	check_frame(&a.sf.f, "parse_line");
	ifn = strnlen(a.ifname, sizeof(a.ifname));
	FUZZ_CHECK(ifn >= 1 && ifn < BKD_IFNAME_MAX, "interface name of %zu characters", ifn);

	/* Round trip. */
	n = candump_format_line(&a.sf, a.ifname, text, sizeof(text));
	FUZZ_CHECK(n > 0 && (size_t)n < sizeof(text), "format_line gave %d", n);
	memset(&b, 0, sizeof(b));
	kind = candump_parse_line(text, &b, err, sizeof(err));
	FUZZ_CHECK(kind == BKD_CANDUMP_FRAME, "own line refused: '%s': %s", text, err);
	FUZZ_CHECK(b.sf.t_us == a.sf.t_us, "time %llu came back as %llu ('%s')",
		   (unsigned long long)a.sf.t_us, (unsigned long long)b.sf.t_us, text);
	FUZZ_CHECK(strcmp(a.ifname, b.ifname) == 0, "interface '%s' came back as '%s'", a.ifname, b.ifname);
	FUZZ_CHECK(a.sf.f.id == b.sf.f.id && a.sf.f.extended == b.sf.f.extended &&
		   a.sf.f.error == b.sf.f.error && a.sf.f.rtr == b.sf.f.rtr && a.sf.f.fd == b.sf.f.fd &&
		   a.sf.f.len == b.sf.f.len &&
		   (a.sf.f.rtr || memcmp(a.sf.f.data, b.sf.f.data, a.sf.f.len) == 0),
		   "frame changed in a round trip: '%s' -> '%s'", line, text);
	n = candump_format_line(&b.sf, b.ifname, text2, sizeof(text2));
	FUZZ_CHECK(n > 0 && strcmp(text, text2) == 0, "format not stable: '%s' vs '%s'", text, text2);

	check_format_sizes(&a.sf, a.ifname);
	free(line);
	return 0;
}
