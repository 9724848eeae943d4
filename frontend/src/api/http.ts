// The API's errors: the backend's `{"detail": "..."}` answers as ApiError (src/client/index.ts
// raises them for every call).

/** An HTTP error from the API (status 0: the server could not be reached). */
export class ApiError extends Error {
  readonly status: number;
  readonly detail: string;
  readonly body: unknown;

  constructor(status: number, detail: string, body?: unknown) {
    super(detail);
    this.name = 'ApiError';
    this.status = status;
    this.detail = detail;
    this.body = body;
  }

  get isNetwork(): boolean {
    return this.status === 0;
  }
}

/** What a participant reads when the server cannot be reached. */
export const NETWORK_MESSAGE = 'Cannot reach the study server. Check your internet connection; we will keep trying.';

/** The message of an error answer: FastAPI's `detail` (a string, or a list of validation errors). */
export function detailOf(status: number, body: unknown, fallback: string): string {
  if (body && typeof body === 'object' && 'detail' in body) {
    const d = (body as { detail: unknown }).detail;
    if (typeof d === 'string') return d;
    if (Array.isArray(d)) return d.map((x) => (x && typeof x === 'object' && 'msg' in x ? String(x.msg) : String(x))).join('; ');
  }
  return fallback || `request failed (HTTP ${status})`;
}
