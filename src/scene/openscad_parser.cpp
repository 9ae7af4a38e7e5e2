// Lexer and recursive-descent parser for the flattened CSG subset OpenSCAD exports:
//   file      := statement*
//   statement := modifier? NAME '(' [argument (',' argument)*] ')' (';' | '{' statement* '}') | ';'
//   argument  := [NAME '='] value
//   value     := number | '-' value | true | false | undef | string | '[' [value (',' value)*] ']'
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>

#include "rangequad/core/error.h"
#include "rangequad/scene/openscad.h"

namespace rangequad {
namespace {

enum class Tok { Name, Number, String, Punct, End };

struct Token {
    Tok kind = Tok::End;
    std::string text;  // the name, the string's contents, the punctuation character, or the number's spelling
    double number = 0.0;
    int line = 1, column = 1;
};

class Lexer {
public:
    Lexer(const std::string& text, const std::string& file) : s_(text), file_(file) {}

    [[noreturn]] void fail(int line, int column, const std::string& what) const {
        throw InputError(file_ + ": line " + std::to_string(line) + ", column " + std::to_string(column) + ": " + what);
    }

    Token next() {
        skip_space_and_comments();
        Token t;
        t.line = line_;
        t.column = column_;
        if (i_ >= s_.size()) return t;
        const char c = s_[i_];
        if (std::isalpha(static_cast<unsigned char>(c)) || c == '_' || c == '$') {
            while (i_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[i_])) || s_[i_] == '_' || s_[i_] == '$'))
                t.text += advance();
            t.kind = Tok::Name;
            return t;
        }
        if (std::isdigit(static_cast<unsigned char>(c)) || (c == '.' && i_ + 1 < s_.size() &&
                                                            std::isdigit(static_cast<unsigned char>(s_[i_ + 1])))) {
            while (i_ < s_.size() && (std::isdigit(static_cast<unsigned char>(s_[i_])) || s_[i_] == '.')) t.text += advance();
            if (i_ < s_.size() && (s_[i_] == 'e' || s_[i_] == 'E')) {
                t.text += advance();
                if (i_ < s_.size() && (s_[i_] == '+' || s_[i_] == '-')) t.text += advance();
                if (i_ >= s_.size() || !std::isdigit(static_cast<unsigned char>(s_[i_])))
                    fail(t.line, t.column, "malformed number '" + t.text + "'");
                while (i_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i_]))) t.text += advance();
            }
            char* end = nullptr;
            errno = 0;
            t.number = std::strtod(t.text.c_str(), &end);
            if (end != t.text.c_str() + t.text.size()) fail(t.line, t.column, "malformed number '" + t.text + "'");
            t.kind = Tok::Number;
            return t;
        }
        if (c == '"') {
            advance();
            while (true) {
                if (i_ >= s_.size()) fail(t.line, t.column, "unterminated string");
                char d = advance();
                if (d == '"') break;
                if (d == '\\') {
                    if (i_ >= s_.size()) fail(t.line, t.column, "unterminated string");
                    const char e = advance();
                    d = e == 'n' ? '\n' : e == 't' ? '\t' : e == 'r' ? '\r' : e;
                }
                t.text += d;
            }
            t.kind = Tok::String;
            return t;
        }
        if (std::string("(){}[],;=-+*%#!").find(c) != std::string::npos) {
            t.text = std::string(1, advance());
            t.kind = Tok::Punct;
            return t;
        }
        fail(t.line, t.column, std::string("unexpected character '") + c + "'");
    }

private:
    char advance() {
        const char c = s_[i_++];
        if (c == '\n') ++line_, column_ = 1;
        else ++column_;
        return c;
    }
    void skip_space_and_comments() {
        while (i_ < s_.size()) {
            const char c = s_[i_];
            if (std::isspace(static_cast<unsigned char>(c))) {
                advance();
            } else if (c == '/' && i_ + 1 < s_.size() && s_[i_ + 1] == '/') {
                while (i_ < s_.size() && s_[i_] != '\n') advance();
            } else if (c == '/' && i_ + 1 < s_.size() && s_[i_ + 1] == '*') {
                const int line = line_, column = column_;
                advance(), advance();
                while (!(i_ + 1 < s_.size() && s_[i_] == '*' && s_[i_ + 1] == '/')) {
                    if (i_ >= s_.size()) fail(line, column, "unterminated /* comment");
                    advance();
                }
                advance(), advance();
            } else {
                return;
            }
        }
    }

    const std::string& s_;
    const std::string& file_;
    size_t i_ = 0;
    int line_ = 1, column_ = 1;
};

// Nesting beyond these is refused: the parser, the converter and the SDF tree recurse once per level, and a
// file of nothing but "[[[[..." or "group(){group(){..." overflowed the stack (fuzz finding). OpenSCAD's own
// exports nest values twice (matrices, point lists) and statements as deep as the model's modules.
constexpr int kMaxStatementNesting = 500;
constexpr int kMaxValueNesting = 32;

class Parser {
public:
    Parser(const std::string& text, const std::string& file) : lex_(text, file) { tok_ = lex_.next(); }

    std::vector<ScadStatement> parse_file() {
        std::vector<ScadStatement> out;
        while (tok_.kind != Tok::End) parse_statement(out);
        return out;
    }

private:
    bool is(char p) const { return tok_.kind == Tok::Punct && tok_.text[0] == p; }
    std::string describe(const Token& t) const {
        switch (t.kind) {
            case Tok::End: return "end of file";
            case Tok::Name: return "'" + t.text + "'";
            case Tok::Number: return "number " + t.text;
            case Tok::String: return "string \"" + t.text + "\"";
            case Tok::Punct: return "'" + t.text + "'";
        }
        return "?";
    }
    [[noreturn]] void unexpected(const std::string& expected) const {
        lex_.fail(tok_.line, tok_.column, "expected " + expected + ", found " + describe(tok_));
    }
    void expect(char p) {
        if (!is(p)) unexpected(std::string("'") + p + "'");
        tok_ = lex_.next();
    }

    // Counts one level of nesting while alive; refuses the level past `limit`.
    class Nesting {
    public:
        Nesting(int& depth, int limit, const Lexer& lex, const Token& at, const char* what) : depth_(depth) {
            if (++depth_ > limit)
                lex.fail(at.line, at.column, std::string(what) + " nested deeper than " + std::to_string(limit) + " levels");
        }
        ~Nesting() { --depth_; }
        Nesting(const Nesting&) = delete;
        Nesting& operator=(const Nesting&) = delete;

    private:
        int& depth_;
    };

    void parse_statement(std::vector<ScadStatement>& out) {
        if (is(';')) {  // empty statement
            tok_ = lex_.next();
            return;
        }
        const Nesting nesting(statement_depth_, kMaxStatementNesting, lex_, tok_, "statements");
        ScadStatement st;
        if (is('*') || is('%') || is('#') || is('!')) {
            st.modifier = tok_.text[0];
            tok_ = lex_.next();
        }
        if (tok_.kind != Tok::Name) unexpected("a statement name");
        st.name = tok_.text;
        st.line = tok_.line;
        st.column = tok_.column;
        tok_ = lex_.next();
        expect('(');
        if (!is(')')) {
            while (true) {
                ScadArgument a;
                a.line = tok_.line;
                if (tok_.kind == Tok::Name) {
                    // A name followed by '=' names the argument; otherwise it is a value (true, false, undef).
                    const Token name = tok_;
                    tok_ = lex_.next();
                    if (is('=')) {
                        a.name = name.text;
                        tok_ = lex_.next();
                        a.value = parse_value();
                    } else {
                        a.value = keyword_value(name);
                    }
                } else {
                    a.value = parse_value();
                }
                st.arguments.push_back(std::move(a));
                if (is(',')) {
                    tok_ = lex_.next();
                    continue;
                }
                if (is(')')) break;
                unexpected("',' or ')'");
            }
        }
        expect(')');
        if (is(';')) {
            tok_ = lex_.next();
        } else if (is('{')) {
            tok_ = lex_.next();
            while (!is('}')) {
                if (tok_.kind == Tok::End) unexpected("'}'");
                parse_statement(st.children);
            }
            tok_ = lex_.next();
        } else {
            unexpected("';' or '{'");
        }
        out.push_back(std::move(st));
    }

    ScadValue keyword_value(const Token& t) const {
        ScadValue v;
        if (t.text == "true" || t.text == "false") {
            v.kind = ScadValue::Kind::Bool;
            v.boolean = t.text == "true";
        } else if (t.text == "undef") {
            v.kind = ScadValue::Kind::Undef;
        } else if (t.text == "inf" || t.text == "nan") {
            v.kind = ScadValue::Kind::Number;
            v.number = t.text == "inf" ? HUGE_VAL : std::nan("");
        } else {
            lex_.fail(t.line, t.column, "expected a value, found '" + t.text + "'");
        }
        return v;
    }

    ScadValue parse_value() {
        const Nesting nesting(value_depth_, kMaxValueNesting, lex_, tok_, "values");
        ScadValue v;
        if (is('-') || is('+')) {
            const bool neg = is('-');
            const Token sign = tok_;
            tok_ = lex_.next();
            v = parse_value();
            if (v.kind != ScadValue::Kind::Number)
                lex_.fail(sign.line, sign.column, "a sign must be followed by a number");
            if (neg) v.number = -v.number;
            return v;
        }
        if (tok_.kind == Tok::Number) {
            v.kind = ScadValue::Kind::Number;
            v.number = tok_.number;
            tok_ = lex_.next();
            return v;
        }
        if (tok_.kind == Tok::String) {
            v.kind = ScadValue::Kind::String;
            v.text = tok_.text;
            tok_ = lex_.next();
            return v;
        }
        if (tok_.kind == Tok::Name) {
            const Token t = tok_;
            tok_ = lex_.next();
            return keyword_value(t);
        }
        if (is('[')) {
            v.kind = ScadValue::Kind::Vector;
            tok_ = lex_.next();
            if (!is(']')) {
                while (true) {
                    v.items.push_back(parse_value());
                    if (is(',')) {
                        tok_ = lex_.next();
                        continue;
                    }
                    if (is(']')) break;
                    unexpected("',' or ']'");
                }
            }
            tok_ = lex_.next();
            return v;
        }
        unexpected("a value");
    }

    Lexer lex_;
    Token tok_;
    int statement_depth_ = 0, value_depth_ = 0;
};

}  // namespace

std::vector<ScadStatement> parse_openscad_statements(const std::string& text, const std::string& file) {
    return Parser(text, file).parse_file();
}

}  // namespace rangequad
