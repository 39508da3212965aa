// The escapes from the type checker that the contract drivers may not use: a type assertion
// (`x as T`, `<T>x`; `as const` is allowed), a non-null assertion (`x!`), the `any` type, or a
// `@ts-…` comment that silences the compiler. Such an escape would let a wrong generated type
// pass unnoticed. Found on the syntax tree, not by pattern, so comments and strings are not hits.
import ts from "typescript";

export function escapes(fileName: string, text: string): string[] {
  const source = ts.createSourceFile(fileName, text, ts.ScriptTarget.Latest, true);
  const found: string[] = [];
  const report = (node: ts.Node, what: string): void => {
    const { line } = source.getLineAndCharacterOfPosition(node.getStart());
    found.push(`${fileName}:${line + 1}: ${what}: ${node.getText()}`);
  };
  const visit = (node: ts.Node): void => {
    if (ts.isAsExpression(node)) {
      const isConst = ts.isTypeReferenceNode(node.type) && node.type.typeName.getText() === "const";
      if (!isConst) {
        report(node, "type assertion");
      }
    } else if (ts.isTypeAssertionExpression(node)) {
      report(node, "type assertion");
    } else if (ts.isNonNullExpression(node)) {
      report(node, "non-null assertion");
    } else if (node.kind === ts.SyntaxKind.AnyKeyword) {
      report(node, "the any type");
    }
    ts.forEachChild(node, visit);
  };
  visit(source);
  text.split("\n").forEach((line, i) => {
    if (/@ts-(ignore|expect-error|nocheck)/.test(line)) {
      found.push(`${fileName}:${i + 1}: compiler silenced: ${line.trim()}`);
    }
  });
  return found;
}
