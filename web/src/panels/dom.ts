// Building the page's elements: every piece of data goes in as text (textContent), never as
// markup, so a case's title or a loader's message cannot inject anything.

/** The element with this id (index.html has them all; a missing one is a bug, said at once). */
export function byId<T extends HTMLElement = HTMLElement>(id: string): T {
  const el = document.getElementById(id);
  if (!el) throw new Error(`husp: #${id} missing from the page`);
  return el as T;
}

export type Child = Node | string | null | undefined | false;

/** <tag class="className">children…</tag>; strings become text nodes, falsy children are left out. */
export function h<K extends keyof HTMLElementTagNameMap>(
  tag: K,
  className?: string | null,
  ...children: Child[]
): HTMLElementTagNameMap[K] {
  const el = document.createElement(tag);
  if (className) el.className = className;
  for (const c of children) if (c) el.append(c);
  return el;
}
