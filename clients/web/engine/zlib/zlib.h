// The part of zlib's API that core/formats/model_io.cpp uses, for the WebAssembly build only (Debian
// has no zlib for wasm32, and emscripten's zlib port is downloaded at build time). Inflate is
// the page's pako (clients/web/js/local_engine.js passes it in); CRC-32 is computed here.
// Deflate is not needed in the browser: compress2 fails with Z_STREAM_ERROR.
#pragma once

#ifdef __cplusplus
extern "C" {
#endif

typedef unsigned char Bytef;
typedef unsigned long uLong;
typedef unsigned long uLongf;
typedef unsigned int uInt;

#define Z_OK 0
#define Z_STREAM_ERROR (-2)
#define Z_DATA_ERROR (-3)
#define Z_MEM_ERROR (-4)
#define Z_BUF_ERROR (-5)

uLong crc32(uLong crc, const Bytef* buf, uInt len);
int uncompress(Bytef* dest, uLongf* dest_len, const Bytef* source, uLong source_len);
uLong compressBound(uLong source_len);
int compress2(Bytef* dest, uLongf* dest_len, const Bytef* source, uLong source_len, int level);

#ifdef __cplusplus
}
#endif
