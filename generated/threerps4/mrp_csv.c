/*
 * mrp_csv.c: the measurement-CSV reader of mrpgen's standalone calibration programs, copied
 * verbatim into every generated package and included by <robot>_calibrate.c (all static).
 * C99 and the C library only; it knows no robot. The Python reader (mrpgen/data.py) follows
 * the same contract, tested file by file against this one.
 */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ============================================================================ CSV reader
 * The measurement-file syntax of docs/data-format.md section 1, by the same algorithm as
 * mrpgen/data.py (_check_line, _records): UTF-8 text (a byte-order mark at the start is
 * skipped), LF or CRLF line endings, blank lines skipped, RFC 4180 quotes (a quoted field may
 * hold commas, "" for a quote and line breaks), spaces and tabs around a field dropped, at most
 * CSV_MAX_BYTES per record. Plain C99, nothing robot-specific. Every problem is printed as one
 * line "path:line: problem" on stderr and the function returns -1. */

#define CSV_MAX_BYTES 1048576L  /* bytes of one record; line breaks inside it count */
#define CSV_MAX_COLUMNS 4096L   /* fields of the header */
#define CSV_MAX_RECORDS 100000L /* data records after the header */
#define CSV_SHOW 64             /* characters of file text shown in a message, then "..." */

typedef struct {
    FILE *f;
    const char *path;
    long line;          /* physical lines read so far */
    long long offset;   /* file offset of the next byte */
    unsigned char *buf; /* the current physical line */
    size_t buf_cap;
    char *text;         /* the record's stored fields, each stripped and NUL-terminated */
    size_t text_len, text_cap;
    size_t *start;      /* offset in text of each of the first CSV_MAX_COLUMNS fields */
    long nfields;       /* fields of the record (counted beyond CSV_MAX_COLUMNS too) */
    long first_line;    /* line of the record's first byte */
} csv_reader;

/* The UTF-8 sequence at b[i] (i < n): its length with the code point in *cp, 0 if it is
 * invalid (overlong, surrogate, beyond U+10FFFF, bad byte), -1 if it is a valid prefix cut
 * off at n. The same as Python's strict UTF-8 decoder. */
static int csv_utf8(const unsigned char *b, size_t n, size_t i, unsigned long *cp)
{
    const unsigned c = b[i];
    unsigned lo = 0x80, hi = 0xBF;
    int len, j;
    if (c < 0x80) {
        *cp = c;
        return 1;
    }
    if (c >= 0xC2 && c <= 0xDF) {
        len = 2;
        *cp = c & 0x1F;
    } else if (c >= 0xE0 && c <= 0xEF) {
        len = 3;
        *cp = c & 0x0F;
        if (c == 0xE0) lo = 0xA0;
        if (c == 0xED) hi = 0x9F;
    } else if (c >= 0xF0 && c <= 0xF4) {
        len = 4;
        *cp = c & 0x07;
        if (c == 0xF0) lo = 0x90;
        if (c == 0xF4) hi = 0x8F;
    } else {
        return 0;
    }
    for (j = 1; j < len; ++j) {
        if (i + j >= n) return -1;
        if (b[i + j] < lo || b[i + j] > hi) return 0;
        *cp = (*cp << 6) | (b[i + j] & 0x3F);
        lo = 0x80;
        hi = 0xBF;
    }
    return len;
}

/* Escape of code point cp in a quoted text (mrpgen/data.py _escape), or 0 if it stands as is. */
static const char *csv_escape(unsigned long cp, char *out)
{
    switch (cp) {
    case '\\': return "\\\\";
    case '\'': return "\\'";
    case '\t': return "\\t";
    case '\n': return "\\n";
    case '\r': return "\\r";
    default: break;
    }
    if (cp < 0x20 || (cp >= 0x7F && cp <= 0x9F)) {
        sprintf(out, "\\x%02lx", cp);
        return out;
    }
    if (cp == 0x2028 || cp == 0x2029) {
        sprintf(out, "\\u%04lx", cp);
        return out;
    }
    return 0;
}

/* Write s[0..n): its first `show` characters, then "..." if there are more. quoted: in
 * single quotes, escaped (csv_escape; a byte that is not UTF-8 as \xNN), as mrpgen/data.py
 * _quote with show = CSV_SHOW; otherwise as is (text known to need no escape). */
static void csv_put_text_n(FILE *o, const char *s, size_t n, int quoted, size_t show)
{
    const unsigned char *b = (const unsigned char *)s;
    size_t i = 0, shown = 0;
    if (quoted) fputc('\'', o);
    while (i < n && shown < show) {
        unsigned long cp = 0;
        char tmp[16];
        const char *esc;
        int len = csv_utf8(b, n, i, &cp);
        if (len <= 0) {
            fprintf(o, "\\x%02x", (unsigned)b[i]);
            len = 1;
        } else if (quoted && (esc = csv_escape(cp, tmp)) != 0) {
            fputs(esc, o);
        } else {
            fwrite(s + i, 1, (size_t)len, o);
        }
        i += (size_t)len;
        ++shown;
    }
    if (quoted) fputc('\'', o);
    if (i < n) fputs("...", o);
}

static void csv_put_text(FILE *o, const char *s, size_t n, int quoted)
{
    csv_put_text_n(o, s, n, quoted, CSV_SHOW);
}

static void csv_put_quoted(FILE *o, const char *s)
{
    csv_put_text(o, s, strlen(s), 1);
}

/* A column name in "column NAME:": as is when it is short and needs no escape, else quoted. */
/* 1 if s[0..n) is UTF-8 text with no character to escape and at most `limit` characters
 * (limit < 0: any number). */
static int csv_plain(const char *s, size_t n, long limit)
{
    const unsigned char *b = (const unsigned char *)s;
    size_t i = 0;
    long count = 0;
    while (i < n) {
        unsigned long cp = 0;
        char tmp[16];
        const int len = csv_utf8(b, n, i, &cp);
        if (len <= 0 || csv_escape(cp, tmp) || (limit >= 0 && ++count > limit)) return 0;
        i += (size_t)len;
    }
    return 1;
}

static void csv_put_column(FILE *o, const char *name)
{
    const size_t n = strlen(name);
    if (csv_plain(name, n, CSV_SHOW)) fputs(name, o);
    else csv_put_text(o, name, n, 1);
}

/* The file name in a message: as is when it is UTF-8 needing no escape, else quoted (never
 * cut), so that a message is one line whatever the name (mrpgen/data.py _path_label). */
static void csv_put_path(FILE *o, const char *path)
{
    const size_t n = strlen(path);
    const int plain = csv_plain(path, n, -1);
    if (plain) fputs(path, o);
    else csv_put_text_n(o, path, n, 1, (size_t)-1);
}

/* Start a message "path:line: column NAME: " (line 0: none, column 0: none) on stderr. */
static void csv_where(const char *path, long line, const char *column)
{
    csv_put_path(stderr, path);
    if (line > 0) fprintf(stderr, ":%ld: ", line);
    else fputs(": ", stderr);
    if (column) {
        fputs("column ", stderr);
        csv_put_column(stderr, column);
        fputs(": ", stderr);
    }
}

static int csv_fail(const char *path, long line, const char *column, const char *problem)
{
    csv_where(path, line, column);
    fprintf(stderr, "%s\n", problem);
    return -1;
}

static int csv_read_error(const char *path, int err)
{
    csv_where(path, 0, 0);
    if (err == ENOENT) fputs("no such file\n", stderr);
    else if (err == EISDIR) fputs("is a directory, not a file\n", stderr);
    else fprintf(stderr, "cannot read: %s\n", strerror(err));
    return -1;
}

/* p grown (realloc) to hold need bytes, capacity doubled from 256; 0 when out of memory
 * (p is then still valid). need stays below a few MiB here. */
static void *csv_grow(void *p, size_t *cap, size_t need)
{
    size_t c = *cap ? *cap : 256;
    void *q;
    if (need <= *cap) return p;
    while (c < need) c *= 2;
    q = realloc(p, c);
    if (q) *cap = c;
    return q;
}

static int csv_open(csv_reader *r, const char *path)
{
    memset(r, 0, sizeof *r);
    r->path = path;
    r->start = malloc((size_t)CSV_MAX_COLUMNS * sizeof *r->start);
    if (!r->start) return csv_fail(path, 0, 0, "out of memory");
    errno = 0;
    r->f = fopen(path, "rb");
    if (!r->f) return csv_read_error(path, errno);
    return 0;
}

static void csv_close(csv_reader *r)
{
    if (r->f) fclose(r->f);
    free(r->buf);
    free(r->text);
    free(r->start);
    memset(r, 0, sizeof *r);
}

/* Read the next physical line: the bytes before its LF into r->buf, but at most allowed + 1
 * (then the line is too long and the rest is not read). *n: bytes stored; *term: ended by a LF.
 * Returns 1 (a line), 0 (end of file) or -1 (read error, printed). */
static int csv_getline(csv_reader *r, size_t allowed, size_t *n, int *term)
{
    size_t k = 0;
    int c;
    *term = 0;
    while ((c = getc(r->f)) != EOF) {
        if (c == '\n') {
            *term = 1;
            break;
        }
        if (k == r->buf_cap) {
            unsigned char *q = csv_grow(r->buf, &r->buf_cap, k + 1);
            if (!q) return csv_fail(r->path, 0, 0, "out of memory");
            r->buf = q;
        }
        r->buf[k++] = (unsigned char)c;
        if (k > allowed) break;
    }
    if (c == EOF && ferror(r->f)) return csv_read_error(r->path, errno);
    *n = k;
    return k > 0 || *term;
}

/* The first problem of line bytes b[0..n) at file offset base, by position: a NUL byte, a CR
 * that does not end the line (crlf: a CR as the last byte is the CRLF ending), bad UTF-8.
 * cut: the line goes on beyond the record limit, so a character cut off at n is no error. */
static int csv_check_line(const csv_reader *r, long long base, const unsigned char *b, size_t n,
    int crlf, int cut)
{
    size_t i = 0;
    while (i < n) {
        unsigned long cp;
        int len;
        if (b[i] == 0) {
            csv_where(r->path, r->line, 0);
            fprintf(stderr, "not text: NUL byte at offset %lld\n", base + (long long)i);
            return -1;
        }
        if (b[i] == '\r' && !(crlf && i == n - 1)) {
            csv_where(r->path, r->line, 0);
            fprintf(stderr, "carriage return without a line feed at offset %lld (line endings "
                    "must be LF or CRLF)\n", base + (long long)i);
            return -1;
        }
        len = csv_utf8(b, n, i, &cp);
        if (len < 0 && cut) return 0;
        if (len <= 0) {
            csv_where(r->path, r->line, 0);
            fprintf(stderr, "not UTF-8 text (byte 0x%02x at offset %lld)\n", (unsigned)b[i],
                    base + (long long)i);
            return -1;
        }
        i += (size_t)len;
    }
    return 0;
}

/* Append byte c to the field being read (fields beyond CSV_MAX_COLUMNS are only counted). */
static int csv_put(csv_reader *r, int c)
{
    if (r->nfields >= CSV_MAX_COLUMNS) return 0;
    if (r->text_len + 2 > r->text_cap) {
        char *q = csv_grow(r->text, &r->text_cap, r->text_len + 2);
        if (!q) return csv_fail(r->path, 0, 0, "out of memory");
        r->text = q;
    }
    r->text[r->text_len++] = (char)c;
    return 0;
}

static void csv_begin_field(csv_reader *r)
{
    if (r->nfields < CSV_MAX_COLUMNS) r->start[r->nfields] = r->text_len;
}

/* Close the field being read: strip spaces and tabs at both ends, NUL-terminate. */
static int csv_end_field(csv_reader *r)
{
    if (r->nfields < CSV_MAX_COLUMNS) {
        const size_t s = r->start[r->nfields];
        size_t b = s, e = r->text_len;
        while (e > b && (r->text[e - 1] == ' ' || r->text[e - 1] == '\t')) --e;
        while (b < e && (r->text[b] == ' ' || r->text[b] == '\t')) ++b;
        if (b > s) memmove(r->text + s, r->text + b, e - b);
        r->text_len = s + (e - b);
        if (csv_put(r, '\0') < 0) return -1;
    }
    ++r->nfields;
    return 0;
}

/* Field j (j < CSV_MAX_COLUMNS and j < nfields) of the record last read. */
static const char *csv_field(const csv_reader *r, long j)
{
    return r->text + r->start[j];
}

static int csv_too_long(const csv_reader *r)
{
    csv_where(r->path, r->line, 0);
    fprintf(stderr, "line too long (a record may hold at most %ld bytes)\n", CSV_MAX_BYTES);
    return -1;
}

/* Read the next non-blank record: 1 (r->nfields fields, csv_field, r->first_line), 0 at the end
 * of the file, -1 on a problem (printed). */
static int csv_next(csv_reader *r)
{
    enum { START, BARE, QUOTED, AFTER } state = START;
    int in_record = 0;
    long used = 0, quote_line = 0;
    for (;;) {
        const long long base = r->offset;
        size_t n = 0, i, content, skip = 0, allowed;
        int term = 0, got, cut;
        allowed = (size_t)(!in_record ? CSV_MAX_BYTES
                           : used < CSV_MAX_BYTES ? CSV_MAX_BYTES - used : 0);
        got = csv_getline(r, allowed, &n, &term);
        if (got < 0) return -1;
        if (got == 0) {
            if (in_record) return csv_fail(r->path, quote_line, 0, "malformed CSV: unclosed quote");
            return 0;
        }
        ++r->line;
        r->offset += (long long)n + term;
        cut = n > allowed;
        if (in_record && used > CSV_MAX_BYTES) return csv_too_long(r);
        if (csv_check_line(r, base, r->buf, cut ? allowed : n, term && !cut, cut) < 0) return -1;
        if (cut) return csv_too_long(r);
        content = term && n > 0 && r->buf[n - 1] == '\r' ? n - 1 : n;
        if (r->line == 1 && content >= 3 && r->buf[0] == 0xEF && r->buf[1] == 0xBB
            && r->buf[2] == 0xBF)
            skip = 3; /* the byte-order mark */
        if (!in_record) {
            for (i = skip; i < content && (r->buf[i] == ' ' || r->buf[i] == '\t'); ++i) continue;
            if (i == content) continue; /* a blank line */
            in_record = 1;
            used = 0;
            r->first_line = r->line;
            r->nfields = 0;
            r->text_len = 0;
            state = START;
            csv_begin_field(r);
        }
        used += (long)n + 1;
        for (i = skip; i < content; ++i) {
            const int c = r->buf[i];
            if (state == QUOTED) {
                if (c != '"') {
                    if (csv_put(r, c) < 0) return -1;
                } else if (i + 1 < content && r->buf[i + 1] == '"') { /* "" is one quote */
                    if (csv_put(r, '"') < 0) return -1;
                    ++i;
                } else {
                    state = AFTER;
                }
            } else if (c == ',') {
                if (csv_end_field(r) < 0) return -1;
                csv_begin_field(r);
                state = START;
            } else if (state == AFTER) {
                if (c != ' ' && c != '\t')
                    return csv_fail(r->path, r->line, 0,
                                    "malformed CSV: text after the closing quote of a field");
            } else if (c == '"') {
                if (state != START)
                    return csv_fail(r->path, r->line, 0, "malformed CSV: quote inside an "
                                    "unquoted field (quote the whole field)");
                state = QUOTED;
                quote_line = r->line;
            } else if (state == BARE || (c != ' ' && c != '\t')) {
                if (csv_put(r, c) < 0) return -1;
                state = BARE;
            }
        }
        if (state == QUOTED) { /* a line break inside a quoted field */
            if (csv_put(r, '\n') < 0) return -1;
            continue;
        }
        if (csv_end_field(r) < 0) return -1;
        return 1;
    }
}

/* 0: *v is the finite value of s, a plain ASCII decimal [+-](digits[.digits]|.digits)
 * [(e|E)[+-]digits]; 1: s is empty; 2: not such a number; 3: nan, inf, infinity (any case,
 * signed) or a decimal out of the double range. As mrpgen/data.py _number. */
static int csv_number(const char *s, double *v)
{
    const char *p = s, *word;
    int digits = 0;
    if (*p == '\0') return 1;
    if (*p == '+' || *p == '-') ++p;
    word = p;
    while (*p >= '0' && *p <= '9') ++p, ++digits;
    if (*p == '.') {
        ++p;
        while (*p >= '0' && *p <= '9') ++p, ++digits;
    }
    if (digits > 0 && (*p == 'e' || *p == 'E')) {
        const char *q = p + 1;
        if (*q == '+' || *q == '-') ++q;
        if (*q >= '0' && *q <= '9') {
            while (*q >= '0' && *q <= '9') ++q;
            p = q;
        }
    }
    if (digits == 0 || *p != '\0') {
        static const char *const words[] = {"nan", "inf", "infinity"};
        size_t w, i;
        for (w = 0; w < 3; ++w) {
            for (i = 0; words[w][i] && (word[i] | 0x20) == words[w][i]; ++i) continue;
            if (words[w][i] == '\0' && word[i] == '\0') return 3;
        }
        return 2;
    }
    *v = strtod(s, 0); /* correctly rounded, as Python's float */
    return isfinite(*v) ? 0 : 3;
}
