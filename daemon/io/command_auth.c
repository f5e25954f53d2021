/* command_auth.c: HMAC-SHA256 over command_t, with OpenSSL. */
#include "daemon/io/command_auth.h"

#include <errno.h>
#include <fcntl.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static int hexval(int c)
{
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

int CAU_LoadKey(const char *path, cau_key *key, char *err, size_t err_len)
{
  const int fd = open(path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) {
    snprintf(err, err_len, "%s: cannot open: %s", path, strerror(errno));
    return -1;
  }
  struct stat st;
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    snprintf(err, err_len, "%s: not a regular file", path);
    close(fd);
    return -1;
  }
  if (st.st_mode & 077) {
    snprintf(err, err_len, "%s: mode %04o: readable or writable by others than its owner; chmod 600",
             path, (unsigned)(st.st_mode & 07777));
    close(fd);
    return -1;
  }
  char text[160];
  const ssize_t n = read(fd, text, sizeof text - 1);
  close(fd);
  if (n < 0) {
    snprintf(err, err_len, "%s: read: %s", path, strerror(errno));
    return -1;
  }
  text[n] = '\0';
  size_t len = (size_t)n;
  while (len > 0 && (text[len - 1] == '\n' || text[len - 1] == '\r' || text[len - 1] == ' '))
    text[--len] = '\0';
  if (len != 2 * CAU_KEY_BYTES) {
    snprintf(err, err_len, "%s: expected 64 hex digits (a 32-byte key), found %zu characters", path, len);
    return -1;
  }
  for (size_t i = 0; i < CAU_KEY_BYTES; i++) {
    const int hi = hexval(text[2 * i]), lo = hexval(text[2 * i + 1]);
    if (hi < 0 || lo < 0) {
      snprintf(err, err_len, "%s: character %zu is not a hex digit", path, 2 * i + (hi < 0 ? 1 : 2));
      OPENSSL_cleanse(text, sizeof text);
      return -1;
    }
    key->key[i] = (uint8_t)(hi << 4 | lo);
  }
  OPENSSL_cleanse(text, sizeof text);
  return 0;
}

/* HMAC of msg encoded with its mac zeroed. */
static int mac_of(const cau_key *key, const hexforce_command_t *msg, uint8_t out[32])
{
  hexforce_command_t m = *msg;
  memset(m.mac, 0, sizeof m.mac);
  uint8_t buf[1024];
  const int n = hexforce_command_t_encode(buf, 0, (int)sizeof buf, &m);
  if (n < 0)
    return -1;
  unsigned len = 0;
  if (!HMAC(EVP_sha256(), key->key, CAU_KEY_BYTES, buf, (size_t)n, out, &len) || len != 32)
    return -1;
  return 0;
}

int CAU_Sign(const cau_key *key, hexforce_command_t *msg)
{
  uint8_t mac[32];
  if (mac_of(key, msg, mac) != 0)
    return -1;
  memcpy(msg->mac, mac, sizeof mac);
  return 0;
}

/* Checks msg's mac and that msg->counter > *last_counter; on CAU_OK
 * updates *last_counter. */
static cau_verdict CAU_Verify(const cau_key *key, const hexforce_command_t *msg, int64_t *last_counter)
{
  int zero = 1;
  for (int i = 0; i < 32; i++)
    zero &= msg->mac[i] == 0;
  if (zero)
    return CAU_UNSIGNED;
  uint8_t mac[32];
  if (mac_of(key, msg, mac) != 0)
    return CAU_ERROR;
  if (CRYPTO_memcmp(mac, msg->mac, sizeof mac) != 0)
    return CAU_BAD_MAC;
  if (msg->counter <= *last_counter)
    return CAU_REPLAYED;
  *last_counter = msg->counter;
  return CAU_OK;
}

cau_verdict CAU_VerifyPacket(const void *key, const cgt_packet *p, int64_t *last_counter)
{
  hexforce_command_t msg = {.utime = p->utime, .command = (int8_t)p->command,
                            .reason = (char *)(p->reason ? p->reason : ""),   /* encode only reads it */
                            .counter = p->counter, .value = p->value};
  memcpy(msg.mac, p->mac, sizeof msg.mac);
  return CAU_Verify(key, &msg, last_counter);
}
