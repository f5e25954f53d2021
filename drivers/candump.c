/* candump.c: candump log lines in and out (see candump.h). */
#include "drivers/candump.h"

#include <stdio.h>
#include <string.h>

#define FAIL(...) do { if (err_len) snprintf(err, err_len, __VA_ARGS__); return -1; } while (0)

static int hexval(char c)
{
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

int CDL_Parse(const char *line, cdl_record *rec, char *err, size_t err_len)
{
  memset(rec, 0, sizeof *rec);
  const char *p = line;
  if (*p++ != '(')
    FAIL("timestamp: expected '(' at the start of the line");
  int64_t sec = 0;
  int digits = 0;
  while (*p >= '0' && *p <= '9') {
    if (++digits > 18)
      FAIL("timestamp: too many digits in the seconds");
    sec = sec * 10 + (*p++ - '0');
  }
  if (digits == 0 || *p++ != '.')
    FAIL("timestamp: expected seconds.fraction");
  int32_t frac = 0;
  int fd = 0;
  while (*p >= '0' && *p <= '9' && fd < 9) {
    frac = frac * 10 + (*p++ - '0');
    fd++;
  }
  if (fd != 6 && fd != 9)
    FAIL("timestamp: expected 6 or 9 decimals, got %d", fd);
  if (*p++ != ')')
    FAIL("timestamp: expected ')'");
  rec->sec = sec;
  rec->nsec = fd == 6 ? frac * 1000 : frac;
  if (*p++ != ' ')
    FAIL("expected one space after the timestamp");
  size_t n = 0;
  while (*p && *p != ' ' && *p != '\n') {
    if (n + 1 >= CDL_IFNAME_MAX)
      FAIL("interface: name longer than %d characters", CDL_IFNAME_MAX - 1);
    rec->ifname[n++] = *p++;
  }
  if (n == 0 || *p++ != ' ')
    FAIL("interface: expected a name and a space");
  rec->ifname[n] = '\0';

  const char *id0 = p;
  uint32_t id = 0;
  while (hexval(*p) >= 0)
    id = id << 4 | (uint32_t)hexval(*p++);
  const size_t idlen = (size_t)(p - id0);
  if (*p != '#')
    FAIL("frame: expected ID#DATA");
  if (idlen == 3) {
    if (id > CANF_SFF_MASK)
      FAIL("frame: 11-bit id %03X out of range", id);
  } else if (idlen == 8) {
    if (id & CANF_ERR) {   /* candump -e logs error frames with the error flag */
      if (id & ~(CANF_ERR | CANF_EFF_MASK))
        FAIL("frame: error frame id %08X out of range", id);
      id = (id & CANF_EFF_MASK) | CANF_ERR;
    } else if (id > CANF_EFF_MASK) {
      FAIL("frame: 29-bit id %08X out of range", id);
    } else {
      id |= CANF_EFF;
    }
  } else {
    FAIL("frame: id must have 3 (11-bit) or 8 (29-bit) hex digits, got %zu", idlen);
  }
  p++;
  if (*p == '#')
    FAIL("frame: CAN FD frames (##) are not supported");
  if (*p == 'R' || *p == 'r') {
    p++;
    rec->frame.id = id | CANF_RTR;
    if (*p >= '0' && *p <= '8')
      rec->frame.len = (uint8_t)(*p++ - '0');
  } else {
    int len = 0;
    while (hexval(p[0]) >= 0) {
      if (hexval(p[1]) < 0)
        FAIL("frame: odd number of hex digits in the data");
      if (len == 8)
        FAIL("frame: more than 8 data bytes");
      rec->frame.data[len++] = (uint8_t)(hexval(p[0]) << 4 | hexval(p[1]));
      p += 2;
      if (*p == '.')
        p++;   /* cansend accepts dots between bytes */
    }
    rec->frame.id = id;
    rec->frame.len = (uint8_t)len;
  }
  if (*p == ' ' && (p[1] == 'T' || p[1] == 'R') && (p[2] == '\0' || p[2] == '\n' || p[2] == '\r')) {
    rec->direction = p[1];
    p += 2;
  }
  while (*p == '\r' || *p == '\n')
    p++;
  if (*p != '\0')
    FAIL("unexpected text after the frame: '%.20s'", p);
  return 0;
}

int CDL_Format(const cdl_record *rec, int decimals, char *buf, size_t len)
{
  const hf_can_frame *f = &rec->frame;
  if ((decimals != 6 && decimals != 9) || f->len > 8 || rec->nsec < 0 || rec->nsec > 999999999 ||
      rec->sec < 0 || memchr(rec->ifname, '\0', CDL_IFNAME_MAX) == NULL || !rec->ifname[0])
    return -1;
  char frame[40];
  int n;
  if (f->id & CANF_ERR)
    n = snprintf(frame, sizeof frame, "%08X#", (unsigned)((f->id & CANF_EFF_MASK) | CANF_ERR));
  else if (f->id & CANF_EFF)
    n = snprintf(frame, sizeof frame, "%08X#", (unsigned)(f->id & CANF_EFF_MASK));
  else
    n = snprintf(frame, sizeof frame, "%03X#", (unsigned)(f->id & CANF_SFF_MASK));
  if (f->id & CANF_RTR) {
    n += f->len ? snprintf(frame + n, sizeof frame - (size_t)n, "R%d", f->len)
                : snprintf(frame + n, sizeof frame - (size_t)n, "R");
  } else {
    for (int i = 0; i < f->len; i++)
      n += snprintf(frame + n, sizeof frame - (size_t)n, "%02X", f->data[i]);
  }
  const long frac = decimals == 6 ? rec->nsec / 1000 : rec->nsec;
  const int w = snprintf(buf, len, "(%lld.%0*ld) %s %s", (long long)rec->sec, decimals, frac,
                         rec->ifname, frame);
  if (w < 0 || (size_t)w >= len)
    return -1;
  return w;
}
