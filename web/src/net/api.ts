// The HTTP side of the server the page reads: a case, its anatomy meshes.

import type { AnatomyIndex, CaseInfo } from "./messages";
import type { AnatomyMesh } from "../views/body3d";

const caseUrl = (id: string) => `api/cases/${encodeURIComponent(id)}`;

/** The case, or the server's words on why it cannot be had. */
export async function fetchCase(id: string): Promise<{ info: CaseInfo } | { error: string }> {
  const res = await fetch(caseUrl(id));
  if (!res.ok) return { error: await res.text() };
  return { info: (await res.json()) as CaseInfo };
}

/** The case's anatomy meshes (those that came), or null when it has none. */
export async function fetchAnatomy(id: string): Promise<AnatomyMesh[] | null> {
  const res = await fetch(`${caseUrl(id)}/anatomy`);
  if (!res.ok) return null;
  const index = (await res.json()) as AnatomyIndex;
  const meshes: AnatomyMesh[] = [];
  for (const m of index.meshes) {
    const r = await fetch(`${caseUrl(id)}/${m.url}`);
    if (r.ok) meshes.push({ name: m.name, kind: m.kind, colour: m.colour, data: await r.arrayBuffer() });
  }
  return meshes;
}
