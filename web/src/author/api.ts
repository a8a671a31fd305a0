// The studio's HTTP calls (husp/server/author.py; docs/architecture.md lists the routes).
// Every edit answers with the whole studio state.

import type { AuthorContours, AuthorState, AuthorUpload } from "../net/messages";

export class StudioError extends Error {}

async function answer<T>(r: Response): Promise<T> {
  if (r.ok) return (await r.json()) as T;
  let text = `${r.status} ${r.statusText}`;
  try {
    const body = await r.text();
    try {
      text = (JSON.parse(body) as { error?: string }).error ?? body;
    } catch {
      text = body || text;
    }
  } catch {
    /* keep the status line */
  }
  throw new StudioError(text);
}

export async function getState(): Promise<AuthorState> {
  return answer(await fetch("/api/author"));
}

export async function post(path: string, body: unknown = {}): Promise<AuthorState> {
  return answer(
    await fetch(`/api/author/${path}`, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) }),
  );
}

export async function upload(file: File): Promise<AuthorUpload> {
  return answer(await fetch(`/api/author/upload?name=${encodeURIComponent(file.name)}`, { method: "POST", body: file }));
}

/** Frame n's raw grey pixels. */
export async function framePixels(n: number): Promise<Uint8Array> {
  const r = await fetch(`/api/author/frames/${n}`);
  if (!r.ok) throw new StudioError(`frame ${n}: ${r.status}`);
  return new Uint8Array(await r.arrayBuffer());
}

export async function frameContours(n: number): Promise<AuthorContours> {
  return answer(await fetch(`/api/author/frames/${n}/contours`));
}

/** The case's volume resliced at the live probe pose. */
export async function reslicePixels(): Promise<{ px: Uint8Array; width: number; height: number }> {
  const r = await fetch("/api/author/reslice");
  if (!r.ok) throw new StudioError(`reslice: ${await r.text()}`);
  return { px: new Uint8Array(await r.arrayBuffer()), width: Number(r.headers.get("X-Width")), height: Number(r.headers.get("X-Height")) };
}
