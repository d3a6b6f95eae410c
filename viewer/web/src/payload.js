// Reader of the binary frame payload of /api/frame/N (viewer/frame_payload.h, docs/viewer.md):
// "FSVF", uint32 version, uint32 header length, the JSON header, then 4-byte aligned arrays.
// Arrays are views into the response buffer (no copy).

const MAGIC = 'FSVF';
const VERSION = 1;
const TYPES = { float32: Float32Array, uint32: Uint32Array, uint8: Uint8Array };

export function decodeFramePayload(buffer) {
  if (buffer.byteLength < 12) throw new Error(`frame payload too short (${buffer.byteLength} bytes)`);
  const view = new DataView(buffer);
  const magic = String.fromCharCode(...new Uint8Array(buffer, 0, 4));
  if (magic !== MAGIC) throw new Error(`frame payload: expected magic ${MAGIC}, got ${magic}`);
  const version = view.getUint32(4, true);
  if (version !== VERSION) throw new Error(`frame payload: expected version ${VERSION}, got ${version}`);
  const headerLength = view.getUint32(8, true);
  const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 12, headerLength)));
  const dataStart = 12 + headerLength;
  const arrays = {};
  for (const b of header.buffers) {
    const Type = TYPES[b.type];
    if (!Type) throw new Error(`frame payload: buffer ${b.name} has unknown type ${b.type}`);
    if (dataStart + b.offset + b.byte_length > buffer.byteLength) {
      throw new Error(`frame payload: buffer ${b.name} runs past the end`);
    }
    arrays[b.name] = new Type(buffer, dataStart + b.offset, b.count * b.components);
  }
  return { header, arrays };
}
